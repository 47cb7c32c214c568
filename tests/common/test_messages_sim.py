"""Sim jobs on the wire: a job's plan and a SimResult's verdict cross intact; a broken
verdict, figure, motion or job kind is a DecodeError naming the field."""

from __future__ import annotations

import msgpack
import pytest

from locoman.common.errors import DecodeError
from locoman.common.messages import Job, SimResult, decode
from locoman.common.results import SimulationResult
from tests.common.test_messages import SMALL_TRAJECTORY, _body

_SIM = SimResult(
    job_id=3,
    attempt=1,
    worker="w",
    result=SimulationResult(
        False,
        "box_on_table",
        {"box_on_table": False, "saturation": True},
        {"foot_slip": 0.01},
        2.5,
        "mujoco 4.2.0",
        SMALL_TRAJECTORY,
    ),
    token="t",
)


def test_a_sim_job_carries_its_plan():
    """A sim job's plan and a SimResult's verdict, figures and motion cross the wire intact."""
    job = Job(job_id=3, run_id=1, kind="sim", prefix="m0;m1", plan=SMALL_TRAJECTORY, token="t")
    back = decode(job.encode())
    assert back.kind == "sim" and back.plan == SMALL_TRAJECTORY and back.guess is None
    out = decode(_SIM.encode())
    assert isinstance(out, SimResult) and out == _SIM
    assert out.result.criteria == {"box_on_table": False, "saturation": True}
    assert out.result.trajectory == SMALL_TRAJECTORY and out.result.engine == "mujoco 4.2.0"


@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        (("result", "criteria"), {"box_on_table": 1}, "sim_result.result.criteria.box_on_table"),
        (("result", "criteria"), [True], "map of name -> true/false"),
        (("result", "figures"), {"foot_slip": "far"}, "sim_result.result.figures.foot_slip"),
        (("result", "executed"), "yes", "sim_result.result.executed"),
        (("result", "first_failure"), None, "sim_result.result.first_failure"),
        (("result", "wall_time_s"), True, "sim_result.result.wall_time_s"),
        (("result", "trajectory"), {"t": 1}, "sim_result.result.trajectory"),
        (("result",), {"executed": True}, "missing fields"),
    ],
)
def test_bad_sim_results_are_refused(path, value, needle):
    """A SimResult with a mistyped criterion, figure, verdict or motion, or missing fields:
    a DecodeError that names the field."""
    body = _body(_SIM)
    target = body
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(DecodeError, match=needle):
        decode(msgpack.packb(body, use_bin_type=True))


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("kind", "any", "expected 'kin', 'to' or 'sim'"),
        ("kind", "simulate", "expected 'kin', 'to' or 'sim'"),
        ("plan", {"t": {"__nd__": 1}}, "job.plan"),
        ("plan", [1, 2], "job.plan"),
    ],
)
def test_bad_sim_jobs_are_refused(field, value, needle):
    """A job of an unknown kind (a worker kind included) or with a broken plan: DecodeError."""
    body = _body(Job(job_id=3, run_id=1, kind="sim", plan=SMALL_TRAJECTORY, token="t"))
    body[field] = value
    with pytest.raises(DecodeError, match=needle):
        decode(msgpack.packb(body, use_bin_type=True))
