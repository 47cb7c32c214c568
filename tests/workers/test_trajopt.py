"""Problem (10): the full trajectory optimisation converges and validates."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from locoman.common.modes import Prefix
from locoman.common.scenario_files import load_scenario
from locoman.common.trajectory import Trajectory
from locoman.workers.trajopt import solve_sequence
from locoman.workers.trajopt.ipopt_options import CONSTR_VIOL_TOL
from locoman.workers.validate import validate
from tests.common.test_modes import LIFT

FLIGHT = (
    "left_hand=free,right_hand=free,left_foot=floor:stick,right_foot=floor:stick,box_bottom=free"
)
THROW = [LIFT[0], LIFT[2], FLIGHT, LIFT[0].replace("box_bottom=floor", "box_bottom=tabletop")]
#: the throw with the left foot lifted in flight and put down as the box lands
STEP_DOWN = [LIFT[0], LIFT[2], FLIGHT.replace("left_foot=floor:stick", "left_foot=free"), THROW[3]]


@pytest.fixture(scope="module")
def lift(lift_solution):
    return lift_solution


@pytest.mark.slow
def test_lift_and_place_converges_and_validates(lift):
    """Scenario 1 two-handed lift-and-place converges and the validator accepts it."""
    _, r = lift
    assert r.converged, (r.status, r.failures)
    assert r.valid and r.j_res < 1e-6
    assert len(r.durations) == 3 and r.iterations > 0 and np.isfinite(r.j_jerk)


@pytest.mark.slow
def test_each_phase_records_its_violation_history(lift):
    """The lift's result carries each phase's per-iterate violation (IPOPT's iterate 0
    and at least one per iteration), compact, ending within the tolerance of the
    converged solve."""
    _, r = lift
    h, t = r.histories(), r.timings
    assert set(h) == {"phase1_violation", "phase2_violation"}
    # a restoration phase reports a few more iterates than IPOPT's iteration count
    assert len(h["phase1_violation"]) >= t["phase1_iterations"] + 1
    assert len(h["phase2_violation"]) == t["phase2_iterations"] + 1
    assert h["phase2_violation"][-1] <= CONSTR_VIOL_TOL
    assert h["phase1_violation"][0] > h["phase1_violation"][-1]
    assert len(t["phase1_violation"]) + len(t["phase2_violation"]) < 8 * (r.iterations + 2)


@pytest.mark.slow
def test_stage_durations_are_optimised(lift):
    """Phase 2 frees T_k: the lift's durations stay in bounds and shrink below 3 × T_max."""
    sc, r = lift
    lo, hi = sc.trajopt.stage_duration
    assert r.timings["phase"] == 2, r.timings
    assert all(lo - 1e-9 <= t <= hi + 1e-9 for t in r.durations)
    assert sum(r.durations) < 3 * hi - 0.1
    np.testing.assert_allclose(r.trajectory.t[-1], sum(r.durations), atol=1e-9)


@pytest.mark.slow
def test_exported_file_round_trips_through_validate(lift, tmp_path):
    """An exported trajectory file round-trips through ``locoman validate``."""
    from locoman.coordinator.cli import app

    _, r = lift
    assert r.trajectory is not None
    path = tmp_path / "lift.npz"
    r.trajectory.save(path)
    back = Trajectory.load(path)
    np.testing.assert_array_equal(back.q, r.trajectory.q)
    out = CliRunner().invoke(app, ["validate", str(path), "--json"])
    assert out.exit_code == (0 if r.valid else 1), out.output
    assert json.loads(out.output)["valid"] == r.valid


@pytest.mark.slow
def test_throw_converges_validates_and_flies(throw_solution):
    """Scenario 2 two-handed throw converges, validates, and nothing touches the box in flight."""
    sc, r = throw_solution
    assert r.converged, (r.status, r.iterations, r.j_res, r.failures)
    traj = r.trajectory
    flight = traj.mode_index == 2
    on_box = [traj.interfaces.index(n) for n in ("left_hand", "right_hand", "box_bottom")]
    assert np.all(traj.wrenches[flight][:, on_box] == 0.0)  # the feet still stand
    knots = np.flatnonzero(flight)
    assert traj.object_pose[knots, 2].max() - sc.box.size[2] / 2 > sc.table.top  # it flies
    from locoman.common.geometry import table_box
    from locoman.common.robot import coal_distances, collision_pairs, load_robot

    robot = load_robot()
    pairs = [p for p in collision_pairs(["robot_object"], robot.collision)]
    c, h = table_box(sc)
    for i in np.flatnonzero(flight)[1:]:
        d = coal_distances(
            robot.model,
            traj.q[i],
            traj.object_pose[i],
            np.asarray(sc.box.size) / 2,
            c,
            h,
            pairs,
            robot.collision,
        )
        assert d.min() > 0.0


@pytest.mark.slow
def test_a_foot_put_down_as_the_box_lands_validates(step_down_solution):
    """A foot lifted for the throw and put down in c_K validates (at rest q_{N-1} = q_N
    already stands on it), and only knot N − 1 is exempt: that foot through the floor
    at knot N − 2 fails the collision check."""
    sc, r = step_down_solution
    assert r.validated, (r.status, r.iterations, r.failures)
    traj = r.trajectory
    n, lf = traj.n_intervals, traj.interfaces.index("left_foot")
    assert np.all(traj.wrenches[traj.mode_index == 2][:, lf] == 0.0)  # lifted in flight
    assert traj.hold_wrenches[lf, 2] > 0.0  # and carries weight in the hold of c_K
    q = np.array(traj.q)
    q[n - 2, 2] -= 0.02  # the whole robot 2 cm lower, one knot before the exempt one
    assert "collision" in validate(traj.replace(q=q)).failed_checks


@pytest.mark.slow
def test_a_sibling_solution_warm_starts_another_goal_mode(step_down_solution):
    """From a validated sibling's trajectory (the same c_0..c_{K-1}), a goal mode that
    swaps the feet as the box lands is solved from that guess and validates."""
    sc, sibling = step_down_solution
    assert sibling.validated
    lifted = THROW[3].replace("right_foot=floor:stick", "right_foot=free")
    swap = Prefix.parse(";".join([*STEP_DOWN[:3], lifted]), sc)
    r = solve_sequence(sc, swap, guess=sibling.trajectory)
    assert r.validated, (r.status, r.iterations, r.failures)
    assert r.timings["warm_start"] == "guess"
    rf = r.trajectory.interfaces.index("right_foot")
    assert r.trajectory.hold_wrenches[rf].tolist() == [0.0] * 6  # c_K frees it


@pytest.mark.slow
def test_a_to_job_with_a_guess_is_solved_from_it(step_down_solution):
    """The real handler solves a TO job that carries a guess (a retry) from that
    trajectory, not from the job's kinematic configurations (it carries none)."""
    from locoman.common.messages import Job, ToResult
    from locoman.common.scenario_files import scenario_digest
    from locoman.workers.handlers import resolve, run_job

    sc, sibling = step_down_solution
    kept = THROW[3].replace("left_foot=floor:stick", "left_foot=free")  # LF stays lifted
    job = Job(
        job_id=7,
        run_id=1,
        kind="to",
        scenario_digest=scenario_digest(sc.text),
        scenario_name="scenario2",
        scenario_text=sc.text,
        prefix=";".join([*STEP_DOWN[:3], kept]),
        guess=sibling.trajectory,
    )
    out = run_job(resolve("real"), job, "w")
    assert isinstance(out, ToResult), out
    assert out.result.timings["warm_start"] == "guess"
    assert out.result.validated, (out.result.status, out.result.failures)


def test_a_guess_with_other_stages_is_one_line_exit_2(lift_file):
    """``--guess`` with a trajectory of another number of stages: one line, exit 2."""
    from locoman.coordinator.cli import app

    seq = ";".join(LIFT[:3])
    out = CliRunner().invoke(app, ["trajopt", "scenario1", "-s", seq, "--guess", str(lift_file)])
    assert out.exit_code == 2, out.output
    assert "the guess has 3 stages" in out.output and "needs 2 stages" in out.output


def test_bad_sequence_is_one_line_exit_2():
    """A bad sequence is rejected with one line on stderr and exit code 2."""
    from locoman.coordinator.cli import app

    out = CliRunner().invoke(app, ["trajopt", "scenario1", "--sequence", "nonsense=free"])
    assert out.exit_code == 2
    assert len(out.output.strip().splitlines()) == 1


def test_warm_start_integrates_exactly_and_diagnosis_ranks_rows():
    """The warm start meets the integration rows to 1e-9 on every interval but the last
    (where the end-at-rest bounds clip v_N and the box twist to 0); ``violations`` ranks
    row blocks."""
    from locoman.workers.kinematic import solve_prefix
    from locoman.workers.trajopt import build
    from locoman.workers.trajopt.diagnose import violations

    sc = load_scenario("scenario1")
    prefix = Prefix.parse(";".join(LIFT), sc)
    problem = build(sc, prefix, solve_prefix(sc, prefix).configurations)
    report = violations(problem)
    tr, b = problem.transcription, problem.bounds
    _, g = tr.residual(b.x0, b.p)
    g = np.array(g).ravel()
    for block in ("int_q", "int_v", "int_obj", "int_twist"):
        for i in range(tr.N - 1):
            r = tr.grow("dynamics", i, block)
            assert np.max(np.abs(g[r] - b.lbg[r])) < 1e-9, (block, i)
    worst = [v[0] for v in report.values()]
    assert worst == sorted(worst, reverse=True) and worst[0] > 0.0


@pytest.mark.slow
def test_trajopt_cli_json_and_out_file(tmp_path):
    """``locoman trajopt --json --out`` on the lift: converged and valid, and in the file the
    box is set down at rest, the robot ends at rest and every interval's integrated linear
    momentum balance is within 0.01·M·g."""
    from locoman.common.robot import load_robot
    from locoman.coordinator.cli import app
    from locoman.workers.cli.trajopt import JSON_KEYS
    from locoman.workers.validate.kinematics import Scene

    path = tmp_path / "lift.npz"
    out = CliRunner().invoke(
        app, ["trajopt", "scenario1", "--sequence", ";".join(LIFT), "--out", str(path), "--json"]
    )
    d = json.loads(out.output)
    assert set(d) == set(JSON_KEYS)
    assert out.exit_code == 0 and d["converged"] and d["valid"], d
    assert d["validated"] and d["solver"] == "adaptive" and d["j_to"] is not None
    ph = d["phases"]
    assert ph["fallback"] is None
    assert ph["phase"] == 2 and ph["phase1_iterations"] + ph["phase2_iterations"] == d["iterations"]
    assert ph["phase1_s"] + ph["phase2_s"] == pytest.approx(d["solve_time_s"])
    assert CliRunner().invoke(app, ["validate", str(path)]).exit_code == 0
    traj = Trajectory.load(path)
    assert np.max(np.abs(traj.object_twist[-1])) <= 1e-3
    assert np.max(np.abs(traj.v[-1])) <= 1e-3
    sc = traj.scenario_obj()
    robot = load_robot()
    s = Scene(traj, sc, robot, tuple(Prefix.parse(";".join(traj.modes), sc).modes))
    weight = robot.mass * s.gravity
    for i, dt in enumerate(traj.dt):  # recomputed here, independent of the validator's sums
        force = weight + sum(s.wrench(i, n)[:3] for n in s.robot_interfaces)
        drift = (traj.h[i + 1, :3] - traj.h[i, :3]) / dt - force
        assert np.max(np.abs(drift)) <= 0.01 * robot.mass * 9.81, (i, drift)


def _palm_cone_excess(traj) -> float:
    """Largest excess [N·m] of a palm moment over its patch's contact wrench cone."""
    from locoman.common.contact_rules import torsion_limit
    from locoman.common.robot import load_robot
    from locoman.workers.validate.kinematics import Scene

    sc = traj.scenario_obj()
    modes = Prefix.parse(";".join(traj.modes), sc).modes
    s = Scene(traj, sc, load_robot(), tuple(modes))
    worst = -np.inf
    for i in range(traj.n_intervals):
        for st in modes[int(traj.mode_index[i])].states:
            if st.free or sc.interface(st.partner).body != "object":
                continue
            w, (_, Ra) = s.wrench(i, st.interface), s.interface_frame(st.interface, i)
            fn = float(s.interface_frame(st.partner, i)[1][:, 2] @ w[:3])
            hx, hy = sc.interface(st.interface).patch
            mu = sc.interface(st.partner).friction
            lim = [hy * fn, hx * fn, torsion_limit((hx, hy), mu, fn)]
            worst = max(worst, float(np.max(np.abs(Ra.T @ w[3:]) - lim)))
    return worst


@pytest.mark.slow
@pytest.mark.parametrize("which", ["lift_solution", "throw_solution"])
def test_end_state_momentum_and_palm_cones_are_physical(which, request):
    """Lift and throw: robot at rest at the end on a foot, integrated momentum within
    0.01·M·g per interval (robot and box), every palm wrench inside its patch's cone."""
    sc, r = request.getfixturevalue(which)
    assert r.converged, (r.status, r.failures)
    traj, tol = r.trajectory, validate(r.trajectory, sc).tolerances
    assert np.max(np.abs(traj.v[-1])) <= 1e-3
    last = Prefix.parse(";".join(traj.modes), sc).last
    assert not (last["left_foot"].free and last["right_foot"].free)
    for name in (
        "integrated_momentum",
        "integrated_angular_momentum",
        "object_integrated_momentum",
        "object_integrated_angular_momentum",
    ):
        assert r.residuals[name] <= tol[name], name
    from locoman.common.robot import load_robot

    assert tol["integrated_momentum"] == pytest.approx(0.01 * load_robot().mass * 9.81, rel=1e-6)
    assert _palm_cone_excess(traj) <= 1e-6
    if which == "lift_solution":  # placed: the box is set down at rest
        assert np.max(np.abs(traj.object_twist[-1])) <= 1e-3
