"""Stop an IPOPT solve of problem (10) that stays infeasible (an iteration callback).

A sequence the dynamics cannot realise (the search proposes many: a palm that would
have to pull the box up) does not end in IPOPT's infeasibility verdict within the
iteration cap: its restoration phase creeps along a floor of constraint violation
(one such one-palm lift: violation 82 → 0.44 by iteration 180, then 0.43–0.60 in
restoration until the cap at 400). ``StallStop`` watches the largest constraint
violation |g − [lbg, ubg]|∞ [m, rad, N, N·m] of every iterate (the original problem's,
in restoration too) and stops the solve once ``window`` consecutive iterates, from
iteration ``start`` on, all stayed above ``violation``; the result is then
``Stalled_Infeasible`` (not validated, like a solve at the cap, only sooner).

A solver may also be given an *opening* budget (``reset(..., opening=n)``,
``nlp_solvers.NlpSolver.opening``): until an iterate comes within ``OPENING_VIOLATION``
of the constraints, the best violation must halve (``OPENING_FACTOR``) every
``OPENING_WINDOW`` iterates, and it must get there within ``n`` iterates; otherwise the
solve stops with ``SLOW_OPENING``. That is no
verdict on the sequence (the adaptive barrier rule can wander off: one grasp-then-throw
climbed to μ = 10^4.3 with the dual infeasibility at 10^10 and was still at violation 2
after 60 iterations, where the converging solves get below 1 by iterations 19–35), so
the sequence goes to the solver's fallback.

A solve whose iterations *slow down* has lost its way as well: once its multipliers
diverge (a scenario-1 sequence that puts a lifted foot down as the box lands:
max |λ| 10^4 → 10^17 over 70 iterates, inertia correction up to 10^11.7) every
iterate needs more factorisations, 0.08 → 12 s, and the stall rule's 300 iterates
would take hours. The callback stops a solve (``SLOW_ITERATIONS``, no verdict: the
fallback runs, and a fallback that slows down too ends there, not validated) when the
median duration of the last ``SLOW_WINDOW`` iterates exceeds ``SLOWDOWN`` times the
median of iterates 2..11 and ``SLOW_FLOOR`` [s]. Durations are the solving thread's
CPU time (``time.thread_time``), not wall time: a neighbour that takes the core (a
compile, a second solve, a CI host's other jobs) stretches wall time and once stopped a
converging lift as slow; the diverging solve's factorisations cost CPU. Measured on the bench's four
sequences and a validated depth-3 lift (2026-12-20): the converging solves' worst
ratio is 2.3, the wandering opening of the grasp-then-throw 6.4.

Armed with ``reset(..., early=True)`` (phase 1 of every solve, ``solve.py``), it also
stops a solve whose violation has stopped falling far from feasibility, long before
iteration ``START``: ``early_fires``, status ``STALLED_EARLY``, a verdict like
``STATUS`` (not validated, no fallback). In a re-solved scenario-1 search the failing
phase 1s sat on a floor of exactly 0.5 from iterates 35–67 on (or crept down from ~300
in an ``ipopt`` fallback), where the validated ones that were still above 0.3 kept
gaining; constants and margins: ``EARLY_*`` below, docs/trajopt.md "Early stop".
"""

from __future__ import annotations

import statistics
import time

import casadi as ca
import numpy as np

#: the first iteration at which a stall may be declared
START = 200
#: consecutive iterates that must all stay above ``VIOLATION``
WINDOW = 100
#: the violation floor [m, rad, N, N·m]; converging solves dip far below it (≤ 1e-2)
VIOLATION = 0.1
STATUS = "Stalled_Infeasible"
#: the violation [m, rad, N, N·m] an opening must reach within its budget
OPENING_VIOLATION = 1.0
#: until then, the best violation of the last ``OPENING_WINDOW`` iterates must be at most
#: ``OPENING_FACTOR`` times the best before them (2026-12-17 phase-1 histories: the
#: converging lift, throw and grasp-and-lift pass with a window of 20 or more, the throw
#: fails with 15; the one-palm lift stops at 25, the wandering grasp-then-throw at 51)
OPENING_WINDOW = 25
OPENING_FACTOR = 0.5
SLOW_OPENING = "Slow_Opening"
#: iterates slower than this many times the solve's first ones (and ``SLOW_FLOOR``)
SLOWDOWN = 8.0
SLOW_WINDOW = 5  # iterates whose median duration is compared
SLOW_BASE = (1, 11)  # iterates (durations) whose median is the solve's normal pace
SLOW_FLOOR = 0.5  # [s] never stop a solve whose iterates take less than this
SLOW_ITERATIONS = "Slow_Iterations"
#: the early stop (``early_fires``): from iterate ``EARLY_START`` on, a solve whose best
#: violation is above ``EARLY_VIOLATION`` [m, rad, N, N·m] and whose last
#: ``EARLY_WINDOW`` iterates did not better ``EARLY_FACTOR`` × the best before them
#: (a gain under 1 %). From 113 re-solved TO solves of a scenario-1 and a scenario-2
#: search (bench/bench_early_stop.py, docs/trajopt.md "Early stop"): every validated
#: phase 1 (82) still above 0.3 after iterate 60 gained ≥ 13.6 % per 20 iterates; the
#: 31 failing ones sit on a floor (0.5 exactly, or ~200 creeping in an ``ipopt``
#: fallback) and stop at iterates 60–155 instead of 200
EARLY_START = 60
EARLY_WINDOW = 20
EARLY_FACTOR = 0.99
EARLY_VIOLATION = 0.3
STALLED_EARLY = "Stalled_Early"


def _early_rule(start, window, factor, violation) -> tuple[int, int, float, float]:
    """The rule's constants: each argument, or the module's ``EARLY_*`` one when None
    (read at the call, so a bench can switch the rule off)."""
    return (
        EARLY_START if start is None else start,
        EARLY_WINDOW if window is None else window,
        EARLY_FACTOR if factor is None else factor,
        EARLY_VIOLATION if violation is None else violation,
    )


def early_fires(
    history,
    start: int | None = None,
    window: int | None = None,
    factor: float | None = None,
    violation: float | None = None,
) -> bool:
    """True when the early stop fires at the last iterate of this violation history.

    With n the last iterate's index (IPOPT's iterate 0 first): n ≥ ``start``, the best
    violation so far is above ``violation``, and the best of the last ``window``
    iterates is above ``factor`` × the best before them (an argument left out is the
    module's ``EARLY_*`` constant, read at the call).
    """
    start, window, factor, violation = _early_rule(start, window, factor, violation)
    h = np.asarray(history, dtype=float)
    n = len(h) - 1
    if n < max(start, window) or h.min() <= violation:
        return False
    return bool(h[-window:].min() > factor * h[:-window].min())


def early_stop_at(
    history,
    start: int | None = None,
    window: int | None = None,
    factor: float | None = None,
    violation: float | None = None,
) -> int | None:
    """The first iterate at which ``early_fires`` on ``history``, or None (vectorised:
    the bench judges many rules on recorded histories)."""
    start, w, factor, violation = _early_rule(start, window, factor, violation)
    h = np.asarray(history, dtype=float)
    if len(h) <= max(start, w):
        return None
    best = np.minimum.accumulate(h)
    recent = np.lib.stride_tricks.sliding_window_view(h, w).min(axis=1)  # ends at w-1..
    n = np.arange(w, len(h))
    hit = (n >= start) & (best[n] > violation) & (recent[n - w + 1] > factor * best[n - w])
    return int(n[hit][0]) if hit.any() else None


def row_violation(g: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> float:
    """Largest violation of lbg ≤ g ≤ ubg (0 when inside) [the rows' units]."""
    return float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0))


class StallStop(ca.Callback):
    """IPOPT iteration callback of one NLP (``nx`` variables, ``ng`` rows, ``np`` params).

    ``reset(lbg, ubg[, opening])`` before each solve; ``stalled_at`` is the iteration it
    stopped at, or ``None``, and ``stop_status`` why (``STATUS``, ``SLOW_OPENING`` or
    ``SLOW_ITERATIONS``); ``history`` the violations seen, ``stamps`` when [s, ``clock``:
    the thread's CPU time].
    """

    def __init__(
        self,
        name: str,
        nx: int,
        ng: int,
        np_: int,
        start=START,
        window=WINDOW,
        clock=time.thread_time,
    ):
        ca.Callback.__init__(self)
        if window < 1 or start < window:
            raise ValueError(f"need 1 <= window <= start, got window={window}, start={start}")
        self._sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "f": 1, "lam_p": np_}
        self.start, self.window, self.violation = start, window, VIOLATION
        self.lbg = self.ubg = None
        self.history: list[float] = []
        self.clock, self.stamps = clock, []
        self.stalled_at: int | None = None
        self.stop_status: str | None = None
        self.opening: int | None = None
        self.early = False
        self.construct(name, {})

    def reset(
        self, lbg: np.ndarray, ubg: np.ndarray, opening: int | None = None, early: bool = False
    ) -> None:
        """Arm the callback for a solve with these row bounds (and opening budget, and
        the early stop when ``early``)."""
        if opening is not None and opening < 1:
            raise ValueError(f"need an opening budget >= 1 iteration, got {opening}")
        self.lbg, self.ubg = np.asarray(lbg, dtype=float), np.asarray(ubg, dtype=float)
        self.history, self.stalled_at, self.stop_status = [], None, None
        self.opening, self.stamps, self.early = opening, [], early

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        if self.lbg is None:
            return [0]
        g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
        v = row_violation(g, self.lbg, self.ubg)
        self.history.append(v if np.isfinite(v) else np.inf)
        self.stamps.append(self.clock())
        n = len(self.history)
        if self.stalled_at is None:
            if self.opening is not None and self._slow_opening():
                self.stalled_at, self.stop_status = n - 1, SLOW_OPENING
            if self.stalled_at is None and self._slow_iterations():
                self.stalled_at, self.stop_status = n - 1, SLOW_ITERATIONS
            if self.stalled_at is None and self.early and early_fires(self.history):
                self.stalled_at, self.stop_status = n - 1, STALLED_EARLY
            if self.stalled_at is None and n > self.start:
                if min(self.history[-self.window :]) > self.violation:
                    self.stalled_at, self.stop_status = n - 1, STATUS
        return [0 if self.stalled_at is None else 1]

    def _slow_opening(self) -> bool:
        """Still above ``OPENING_VIOLATION`` after the budget, or not halving any more."""
        h, n, w = self.history, len(self.history), OPENING_WINDOW
        if min(h) <= OPENING_VIOLATION:
            return False
        return n > self.opening or (n > w and min(h[-w:]) > OPENING_FACTOR * min(h[:-w]))

    def _slow_iterations(self) -> bool:
        """The last ``SLOW_WINDOW`` iterates took > ``SLOWDOWN`` × the first ones' pace."""
        d = np.diff(self.stamps)
        lo, hi = SLOW_BASE
        if len(d) < hi + SLOW_WINDOW:
            return False
        recent = statistics.median(d[-SLOW_WINDOW:])
        return recent > SLOW_FLOOR and recent > SLOWDOWN * statistics.median(d[lo:hi])
