"""The stall rule: a solve that stays infeasible stops early; converging ones run on."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from locoman.common.modes import Prefix
from locoman.common.scenario_files import load_scenario
from locoman.workers.trajopt.stall import (
    EARLY_FACTOR,
    EARLY_START,
    EARLY_VIOLATION,
    EARLY_WINDOW,
    OPENING_VIOLATION,
    OPENING_WINDOW,
    SLOW_FLOOR,
    SLOW_ITERATIONS,
    SLOW_OPENING,
    SLOWDOWN,
    STALLED_EARLY,
    STATUS,
    VIOLATION,
    StallStop,
    early_stop_at,
)

ONE_PALM = [
    "left_hand=free,right_hand=free,left_foot=floor:stick,right_foot=floor:stick,box_bottom=floor:stick",
    "left_hand=free,right_hand=box_right:stick,left_foot=free,right_foot=floor:stick,box_bottom=free",
    "left_hand=free,right_hand=box_right:stick,left_foot=floor:stick,right_foot=floor:stick,box_bottom=tabletop:stick",
]


#: a throw (two palms lift, release, the box flies) whose box lands under one palm
ONE_PALM_THROW = [
    ONE_PALM[0],
    "left_hand=box_left:stick,right_hand=box_right:stick,left_foot=floor:stick,right_foot=floor:stick,box_bottom=free",
    "left_hand=free,right_hand=free,left_foot=floor:stick,right_foot=floor:stick,box_bottom=free",
    "left_hand=free,right_hand=box_right:stick,left_foot=floor:stick,right_foot=floor:stick,box_bottom=tabletop:stick",
]


def _feed(cb: StallStop, violations) -> list[int]:
    """Call the callback as IPOPT would, with g off its bounds [0, 0] by each violation."""
    names = ca.nlpsol_out()
    out = []
    for v in violations:
        arg = [np.zeros(cb.size1_in(i)) for i in range(len(names))]
        arg[names.index("g")] = np.array([0.0, v, -0.5 * v])
        out.append(int(np.asarray(cb.eval(arg)[0]).ravel()[0]))
    return out


def test_stall_rule_fires_only_after_a_whole_window_above_the_floor():
    """With start 20 / window 10: 30 iterates at 0.5 stop at iteration 20; one dip below
    the floor inside the window keeps the solve going until a full window is above it."""
    cb = StallStop("t_stall", 2, 3, 0, start=20, window=10)
    cb.reset(np.zeros(3), np.zeros(3))
    ret = _feed(cb, [0.5] * 30)
    assert ret.index(1) == 20 and cb.stalled_at == 20
    cb.reset(np.zeros(3), np.zeros(3))
    ret = _feed(cb, [0.5] * 15 + [0.5 * VIOLATION] + [0.5] * 14)
    assert ret.index(1) == 25 and cb.stalled_at == 25
    cb.reset(np.zeros(3), np.zeros(3))
    assert set(_feed(cb, [0.5] * 19 + [1e-3] * 30)) == {0} and cb.stalled_at is None
    with pytest.raises(ValueError, match="window"):
        StallStop("t_bad", 2, 3, 0, start=5, window=10)


def test_opening_budget_stops_a_solve_that_never_came_near_the_constraints():
    """With an opening budget of 5: five iterates above violation 1 stop the solve at
    iteration 5 as a slow opening; one iterate at 1 keeps it going; no budget, no stop."""
    cb = StallStop("t_open", 2, 3, 0, start=20, window=10)
    cb.reset(np.zeros(3), np.zeros(3), opening=5)
    assert _feed(cb, [3.0] * 8).index(1) == 5
    assert cb.stalled_at == 5 and cb.stop_status == SLOW_OPENING
    cb.reset(np.zeros(3), np.zeros(3), opening=5)
    assert set(_feed(cb, [3.0, OPENING_VIOLATION] + [3.0] * 10)) == {0}
    cb.reset(np.zeros(3), np.zeros(3))
    assert set(_feed(cb, [3.0] * 10)) == {0} and cb.stop_status is None
    with pytest.raises(ValueError, match="opening budget"):
        cb.reset(np.zeros(3), np.zeros(3), opening=0)


def test_opening_must_halve_its_violation_every_window():
    """Within a long budget, an opening whose best violation stops halving for a whole
    window stops there; one that shrinks by 10 % per iterate runs on until it is below 1."""
    cb = StallStop("t_halve", 2, 3, 0, start=200, window=100)
    cb.reset(np.zeros(3), np.zeros(3), opening=150)
    ret = _feed(cb, [80.0 - 0.2 * k for k in range(60)])
    assert ret.index(1) == OPENING_WINDOW and cb.stop_status == SLOW_OPENING
    cb.reset(np.zeros(3), np.zeros(3), opening=150)
    assert set(_feed(cb, [100.0 * 0.9**k for k in range(80)])) == {0}


def _falls_to(floor: float, at: int, n: int) -> list[float]:
    """A violation that halves from 400 every few iterates, reaches ``floor`` at iterate
    ``at`` and stays there, bumping up to 2 × floor every seventh iterate."""
    head = [max(floor, 400.0 * (floor / 400.0) ** (k / at)) for k in range(at)]
    tail = [2 * floor if k % 7 == 3 else floor for k in range(n - at)]
    return head + tail


def test_early_stop_fires_on_a_violation_that_stops_falling_far_from_feasibility():
    """A violation that creeps down to a floor of 0.5 by iterate 45 (the failed lifts'
    shape) stops with ``Stalled_Early`` once a whole window has not bettered it, at the
    iterate ``early_stop_at`` predicts; unarmed, the callback lets it run."""
    h = _falls_to(0.5, 45, 120)
    expected = max(EARLY_START, 45 + EARLY_WINDOW)
    assert early_stop_at(h) == expected
    cb = StallStop("t_early", 2, 3, 0)
    cb.reset(np.zeros(3), np.zeros(3), early=True)
    ret = _feed(cb, h)
    assert ret.index(1) == expected and cb.stalled_at == expected
    assert cb.stop_status == STALLED_EARLY
    cb.reset(np.zeros(3), np.zeros(3))
    assert set(_feed(cb, h)) == {0} and cb.stop_status is None


def test_early_stop_spares_violations_that_keep_falling_or_are_near_feasibility():
    """A violation that falls by 2 % an iterate from 600 (the slowest validated phase 1,
    an ``ipopt`` fallback) with plateaus one iterate shorter than the window, one whose
    floor is the rule's threshold, and one that gains just over 1 − factor per window
    all run on; a flat one stops at ``EARLY_START``."""
    slow, v = [], 600.0
    for k in range(300):
        flat = 70 <= k < 70 + EARLY_WINDOW - 1 or 150 <= k < 150 + EARLY_WINDOW - 1
        v = v if flat else 0.98 * v
        slow.append(v)
    assert early_stop_at(slow) is None
    assert early_stop_at(_falls_to(EARLY_VIOLATION, 20, 150)) is None
    creep = [EARLY_FACTOR ** (1.01 * k / EARLY_WINDOW) for k in range(200)]
    assert early_stop_at(creep) is None and early_stop_at([1.0] * 200) == EARLY_START
    cb = StallStop("t_falls", 2, 3, 0, start=1000, window=500)  # the late rule off
    cb.reset(np.zeros(3), np.zeros(3), early=True)
    assert set(_feed(cb, slow)) == {0} and cb.stop_status is None


class _Clock:
    """A clock whose iterates last ``steps[k]`` seconds each."""

    def __init__(self, steps):
        self.t, self.steps = 0.0, list(steps)

    def __call__(self):
        self.t += self.steps.pop(0) if self.steps else 0.0
        return self.t


def test_iterations_that_slow_down_stop_the_solve():
    """Iterates of 0.1 s then of 10× (and > the floor) stop the solve once the last five's
    median is that slow; 5× slower, or slow iterates under the floor, run on."""
    slow = 1.25 * max(SLOW_FLOOR, 0.1 * SLOWDOWN)
    cb = StallStop("t_slow", 2, 3, 0, clock=_Clock([0.1] * 20 + [slow] * 10))
    cb.reset(np.zeros(3), np.zeros(3))
    ret = _feed(cb, [0.5] * 30)
    assert ret.index(1) == 22 and cb.stop_status == SLOW_ITERATIONS
    cb = StallStop("t_five", 2, 3, 0, clock=_Clock([0.2] * 20 + [1.0] * 20))
    cb.reset(np.zeros(3), np.zeros(3))
    assert set(_feed(cb, [0.5] * 40)) == {0}
    fast = 0.5 * SLOW_FLOOR / SLOWDOWN
    cb = StallStop("t_floor", 2, 3, 0, clock=_Clock([fast] * 20 + [0.9 * SLOW_FLOOR] * 20))
    cb.reset(np.zeros(3), np.zeros(3))
    assert set(_feed(cb, [0.5] * 40)) == {0} and cb.stop_status is None


def test_slowdown_counts_the_solving_threads_cpu_time_not_wall_time():
    """Iterates that wait (a busy host: wall time passes, the thread's CPU time does
    not) never stop a solve as slow; the default clock is the thread's CPU time."""
    import time

    cb = StallStop("t_wait", 2, 3, 0)
    cb.reset(np.zeros(3), np.zeros(3))
    assert set(_feed(cb, [0.5] * 16)) == {0}
    t0 = time.perf_counter()
    for _ in range(6):
        time.sleep(1.2 * SLOW_FLOOR)
        assert _feed(cb, [0.5]) == [0]
    assert time.perf_counter() - t0 > 6 * SLOW_FLOOR and cb.stop_status is None


def test_the_callback_stops_where_the_offline_rule_says():
    """On random walks of the violation the callback stops at ``early_stop_at``'s
    iterate (the bench judges the rule offline with the latter), or not at all."""
    rng = np.random.default_rng(7)
    fired = 0
    for i in range(40):
        h = list(np.exp(np.cumsum(rng.normal(-0.02, 0.3, size=150))))
        cb = StallStop(f"t_walk{i}", 2, 3, 0, start=1000, window=500)
        cb.reset(np.zeros(3), np.zeros(3), early=True)
        ret = _feed(cb, h)
        k = early_stop_at(h)
        assert (ret.index(1) if 1 in ret else None) == k
        fired += k is not None
    assert 0 < fired < 40


@pytest.mark.slow
def test_a_recorded_failing_throw_stops_early_and_the_late_stall_rule_still_stops_it(
    monkeypatch,
):
    """A scenario-1 throw whose box lands on the table under one palm (recorded failing
    in a search: 191 iterations, the late stall rule) stops as ``Stalled_Early`` in phase
    1 of the ``adaptive`` solver, with no fallback, in under a third of the iterations
    the late rule needs (which, with the early stop off, still stops it before the cap);
    neither is validated. The one-palm lift stops before the cap too."""
    from locoman.workers.trajopt import solve_sequence, stall

    sc = load_scenario("scenario1")
    prefix = Prefix.parse(";".join(ONE_PALM_THROW), sc)
    early = solve_sequence(sc, prefix)
    assert early.status == STALLED_EARLY and not early.validated
    assert early.solver == "adaptive" and "fallback_solver" not in early.timings
    assert set(early.histories()) == {"phase1_violation"}
    lift = solve_sequence(sc, Prefix.parse(";".join(ONE_PALM), sc))
    assert lift.status in (STALLED_EARLY, STATUS) and not lift.validated
    assert lift.iterations < sc.trajopt.max_iterations
    monkeypatch.setattr(stall, "EARLY_START", 10**6)
    late = solve_sequence(sc, prefix)
    assert late.status == STATUS and not late.validated
    assert late.iterations < sc.trajopt.max_iterations
    assert len(late.histories()["phase1_violation"]) > stall.START
    assert 3 * early.iterations < late.iterations
