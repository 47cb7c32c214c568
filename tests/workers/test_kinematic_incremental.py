"""Problem (8) solvers: the incremental solve (q_D only) against the joint IPOPT solve,
the ``nlp_solver`` scenario option, the fallback, the re-check's coal pre-filter and the
worker processes' thread pinning."""

from __future__ import annotations

import dataclasses
import importlib
import os

import numpy as np
import pytest

from locoman.common.geometry import table_box
from locoman.common.robot import coal_distances, collision_pairs, load_robot
from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic import solve_prefix
from locoman.workers.kinematic.recheck import _closest, _lower_bounds, recheck
from tests.workers.test_kinematic import FLOAT, LIFT, ONE_HAND, THROW, prefix

S1, S2 = load_scenario("scenario1"), load_scenario("scenario2")
solve_module = importlib.import_module("locoman.workers.kinematic.solve")


def with_solver(scenario, name):
    kin = dataclasses.replace(scenario.kinematic, nlp_solver=name, statics_check=False)
    return dataclasses.replace(scenario, kinematic=kin)


@pytest.fixture(scope="module")
def parents():
    """Joint-solve results of the parents used below (keyed by their mode lists)."""
    out = {}
    for sc, modes in ((S1, LIFT[:2]), (S1, LIFT[:3]), (S1, ONE_HAND[:3]), (S2, THROW[:2])):
        out[(sc.name, len(modes), modes[-1])] = solve_prefix(
            with_solver(sc, "ipopt"), prefix(sc, modes)
        )
    return out


def parent_of(parents, sc, modes):
    return parents[(sc.name, len(modes) - 1, modes[-2])]


@pytest.mark.parametrize(
    "sc,modes",
    [(S1, LIFT[:3]), (S1, LIFT), (S1, ONE_HAND), (S2, THROW[:3])],
    ids=["lift2", "lift3", "one_hand3", "throw2"],
)
def test_incremental_and_ipopt_agree(parents, sc, modes):
    """From the same parent configurations both solvers give the same verdict."""
    parent = parent_of(parents, sc, modes)
    assert parent.feasible, parent.reason
    p = prefix(sc, modes)
    new = solve_prefix(with_solver(sc, "incremental"), p, parent.configurations)
    old = solve_prefix(with_solver(sc, "ipopt"), p, parent.configurations)
    assert new.feasible == old.feasible, (new.reason, old.reason)
    assert old.solver == "ipopt"


def test_incremental_keeps_the_parent_configurations(parents):
    """A prefix the incremental solver certifies keeps q_0..q_{D-1} of its parent."""
    parent = parent_of(parents, S1, LIFT)
    r = solve_prefix(S1, prefix(S1, LIFT), parent.configurations)
    assert r.feasible and r.solver == "incremental" and r.to_dict()["solver"] == "incremental"
    assert len(r.configurations) == 4
    for (q, o), (qp, op) in zip(r.configurations[:3], parent.configurations, strict=True):
        assert np.array_equal(q, qp) and np.array_equal(o, op)


def test_fallback_when_the_fast_solver_fails(parents, monkeypatch):
    """When the incremental solve does not certify a prefix, the joint IPOPT solve decides."""
    parent = parent_of(parents, S1, LIFT)
    real = solve_module.solve_incremental

    def failing(*args):
        r = real(*args)
        return dataclasses.replace(r, feasible=False, reason="forced")

    monkeypatch.setattr(solve_module, "solve_incremental", failing)
    r = solve_prefix(S1, prefix(S1, LIFT), parent.configurations)
    assert r.feasible and r.solver == "ipopt" and r.attempts >= 2


def test_infeasible_child_is_decided_by_ipopt():
    """An infeasible child (the box floats onto the table) is refused via the fallback
    (the statics check, which refuses the floating parent itself, off)."""
    s2 = with_solver(S2, "incremental")
    parent = solve_prefix(s2, prefix(s2, FLOAT[:2]))
    assert parent.feasible, parent.reason
    r = solve_prefix(s2, prefix(s2, FLOAT), parent.configurations)
    assert not r.feasible and r.solver == "ipopt" and "unlaunched_flight" in (r.reason or "")


def test_no_warm_start_uses_the_joint_solve():
    """Without the parent's configurations the incremental option solves problem (8) jointly."""
    r = solve_prefix(S1, prefix(S1, LIFT[:2]))
    assert r.feasible and r.solver == "ipopt"


def test_recheck_prefilter_is_exact(parents):
    """The re-check's lower bounds never exceed coal's distances and keep coal's minimum."""
    robot = load_robot(S1.robot.locked_joints)
    pairs = collision_pairs(spheres=robot.collision)
    tc, th = table_box(S1)
    half = np.asarray(S1.box.size) / 2
    for r in parents.values():
        for q, o in r.configurations:
            d = coal_distances(robot.model, q, o, half, tc, th, pairs, robot.collision)
            lb = _lower_bounds(robot, q, np.asarray(o), half, tc, th, pairs)
            assert np.all(lb <= d + 1e-9)
            assert _closest(robot, q, o, half, tc, th, pairs, 0.03)[0] == pytest.approx(d.min())


def test_worker_processes_get_one_blas_thread(monkeypatch):
    """Spawned worker processes start with OMP/OpenBLAS/MKL thread counts of 1."""
    from locoman.workers import pool

    seen = {}

    class FakeProcess:
        def __init__(self, **kwargs):
            pass

        def start(self):
            seen.update({k: os.environ.get(k) for k in pool.THREAD_ENV})

    class FakeContext:
        Process = FakeProcess

    for k in pool.THREAD_ENV:
        monkeypatch.setenv(k, "4")
    p = pool.Pool.__new__(pool.Pool)
    p.config, p._ctx = None, FakeContext()
    p._spawn()
    assert seen == {k: "1" for k in pool.THREAD_ENV}


def test_recheck_from_the_last_configuration(parents):
    """``recheck(start=D)`` passes what the full re-check passes, refuses a tampered q_D
    (foot lifted off the floor) and refuses a start outside 1..D."""
    robot = load_robot(S1.robot.locked_joints)
    r = solve_prefix(S1, prefix(S1, LIFT), parent_of(parents, S1, LIFT).configurations)
    p, cfg, margin = prefix(S1, LIFT), r.configurations, S1.kinematic.collision_margin
    full, last = recheck(S1, robot, p, cfg, margin), recheck(S1, robot, p, cfg, margin, start=3)
    assert full.ok and last.ok
    assert last.max_violation <= full.max_violation + 1e-12
    q, o = cfg[-1]
    lifted = q.copy()
    lifted[2] += 0.02  # the whole robot 2 cm up: both soles leave the floor
    bad = recheck(S1, robot, p, [*cfg[:-1], (lifted, o)], margin, start=3)
    assert not bad.ok and any("contact_distance" in f for f in bad.failures)
    with pytest.raises(ValueError, match="start must be in 1..3"):
        recheck(S1, robot, p, cfg, margin, start=4)


def test_compile_setting_is_parsed(monkeypatch):
    """``LOCOMAN_KIN_COMPILE`` is 0 (none), N (depths up to N) or all; else refused."""
    from locoman.workers.kinematic.compiled import compiled_depths

    cases = (("", 0), ("0", 0), ("1", 1), ("2", 2), ("all", 1 << 30), ("ALL", 1 << 30))
    for value, depth in cases:
        monkeypatch.setenv("LOCOMAN_KIN_COMPILE", value)
        assert compiled_depths() == depth
    for bad in ("-1", "two", "1.5"):
        monkeypatch.setenv("LOCOMAN_KIN_COMPILE", bad)
        with pytest.raises(ValueError, match="valid: 0, 1, 2, ... .up to that depth., all"):
            compiled_depths()
