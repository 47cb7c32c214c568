"""The last-configuration relaxation of problem (8): its modes, soundness and verdicts."""

from __future__ import annotations

import pytest

from locoman.common.modes import Mode, Prefix
from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic import solve_prefix
from locoman.workers.kinematic.relaxed import anchored_mode, relaxation, touching_mode
from locoman.workers.kinematic.solve import SUCCESS, _run, check_last

S1, S2 = load_scenario("scenario1"), load_scenario("scenario2")


def mode(lh: str, rh: str, bb: str, lf: str = "floor:stick", rf: str = "floor:stick") -> str:
    return f"left_hand={lh},right_hand={rh},left_foot={lf},right_foot={rf},box_bottom={bb}"


INIT = mode("free", "free", "floor:stick")
HOLD = mode("box_left:stick", "box_right:stick", "free")
#: lift with both palms, then set the box on the tabletop and let go at once
LIFT_RELEASE = [INIT, HOLD, mode("free", "free", "tabletop:stick")]
#: a foot lifted first, then the lift, then the placement with the foot down again
STEP_LIFT = [
    INIT,
    mode("free", "free", "floor:stick", lf="free"),
    mode("box_left:stick", "box_right:stick", "free", lf="free"),
    mode("box_left:stick", "box_right:stick", "tabletop:stick"),
]


def prefix(scenario, modes) -> Prefix:
    return Prefix.parse(";".join(modes), scenario)


def test_anchored_mode_keeps_only_contacts_held_since_c0():
    """c_0* keeps an interface's c_0 contact only if every mode before c_D holds it."""
    p = prefix(S1, STEP_LIFT)
    anchored = anchored_mode(p)
    assert anchored["right_foot"] == p.modes[0]["right_foot"]  # stands throughout
    assert anchored["left_foot"].free  # lifted at c_1
    assert anchored["box_bottom"].free  # leaves the floor at c_2
    assert anchored["left_hand"].free and anchored["right_hand"].free


def test_touching_mode_adds_the_contacts_c_d_releases():
    """c_D* holds c_D's contacts and those of c_{D-1} that c_D lets go (9b)."""
    p = prefix(S2, LIFT_RELEASE)
    touch = touching_mode(p)
    assert touch["left_hand"] == p.modes[1]["left_hand"]
    assert touch["right_hand"] == p.modes[1]["right_hand"]
    assert touch["box_bottom"] == p.modes[2]["box_bottom"]
    assert isinstance(touch, Mode) and touch.interfaces == p.last.interfaces


def test_relaxation_needs_depth_two():
    """A depth-1 prefix has no relaxation (q_D alone is the whole problem)."""
    with pytest.raises(ValueError, match="depth >= 2"):
        relaxation(S1, prefix(S1, LIFT_RELEASE[:2]), None)


@pytest.mark.parametrize("name,modes", [("release", LIFT_RELEASE), ("step", STEP_LIFT)])
def test_a_feasible_prefix_s_last_configuration_solves_its_relaxation(name, modes):
    """Soundness on scenario 1: q_D of a solution of (8), as the relaxation's start, is
    already (nearly) feasible for it, so the relaxation converges from it at once."""
    full = solve_prefix(S1, prefix(S1, modes))
    assert full.feasible, full.reason
    problem = relaxation(S1, prefix(S1, modes), full.configurations[-1])
    _, status, iterations, _ = _run(problem)
    assert status in SUCCESS and iterations <= 30, (status, iterations)
    result, trace = check_last(S1, prefix(S1, modes))
    assert result.feasible and result.solver == "relaxed", trace


def test_held_box_on_the_high_table_is_refused_by_the_relaxation():
    """Scenario 2: palms that held the box still touch it as it lands on the 1.6 m top, so
    q_D alone is out of reach; the prefix is refused before any joint solve, with a reason
    that names the three relaxation attempts, and configurations shaped q_0..q_D."""
    p = prefix(S2, LIFT_RELEASE)
    result, trace = check_last(S2, p)
    assert not result.feasible and len(trace) == 2, trace  # no parent: standing, crouch
    parent = solve_prefix(S2, prefix(S2, LIFT_RELEASE[:2]))
    assert parent.feasible
    r = solve_prefix(S2, p, warm_start=list(parent.configurations))
    assert not r.feasible and r.solver == "relaxed", (r.solver, r.reason)
    assert r.reason.startswith("relaxed: q_D alone is infeasible [incremental:"), r.reason
    for seed in ("last", "standing", "crouch"):
        assert r.reason.count(f"relaxed {seed}:") == 1, r.reason
    assert len(r.configurations) == p.depth + 1 and r.iterations > 0
