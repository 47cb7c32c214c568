"""``build``: problem (8) for one prefix, as parameters and bounds of the shared NLP.

The NLP of a depth is built once per process (``get_nlp``) and reused by every
prefix of that depth; ``build`` only computes numbers: the parameter vector
(q_0, references, box and table sizes, nominal posture, weights), the variable
bounds (joint limits around the references) and the constraint bounds that switch
each block on or off for this prefix's modes (``common.contact_rules``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from locoman.common.contact_rules import (
    consist_on,
    contact_on,
    exempt_pairs,
    patch_limits,
    touching,
)
from locoman.common.errors import SolverError
from locoman.common.geometry import table_box
from locoman.common.initial_state import Config, initial_configuration
from locoman.common.modes import Prefix, check_sequence
from locoman.common.reach import goal_centre_z
from locoman.common.robot import RobotModel, load_robot
from locoman.common.scenario import Scenario
from locoman.workers.kinematic.background import BackgroundSolver
from locoman.workers.kinematic.nlp import KinematicNLP, structure_key
from locoman.workers.runtime import configure_solver_process

_NLPS: dict[tuple, BackgroundSolver] = {}
#: Normal alignment bound: n_A · n_P ≤ −0.5 picks the opposed branch of the contact.
NORMAL_OPPOSED = -0.5


#: IPOPT settings of the "incremental" solver (q_D only, from the parent's q_{D-1}):
#: measured on 50 prefixes, the never-monotone globalisation of the adaptive barrier
#: update takes ~8 % fewer iterations; the iteration cap makes a failure cheap (the
#: joint solve decides it).
INCREMENTAL_OPTIONS = {
    "ipopt.adaptive_mu_globalization": "never-monotone-mode",
    "ipopt.max_iter": 100,
}


def get_nlp(
    scenario: Scenario, depth: int, incremental: bool = False, wait: bool = False
) -> KinematicNLP:
    """The NLP for prefixes of ``depth`` (built on first use, then cached per process);
    ``incremental``: the depth-1 NLP with ``INCREMENTAL_OPTIONS`` (for ``build_last``).
    Compiled under ``LOCOMAN_KIN_COMPILE`` in the background (``background.py``);
    ``wait``: block until this process's compile ends (benchmarks)."""
    key = (structure_key(scenario, depth), incremental)
    if key not in _NLPS:
        configure_solver_process()
        options = None
        if incremental:
            options = dict(INCREMENTAL_OPTIONS)
            options["ipopt.max_iter"] = min(
                options["ipopt.max_iter"], scenario.kinematic.max_iterations
            )
        _NLPS[key] = BackgroundSolver(scenario, depth, options)
    return _NLPS[key].wait() if wait else _NLPS[key].get()


@dataclass
class KinematicProblem:
    """Problem (8) for one prefix: the shared NLP plus this prefix's numbers."""

    scenario: Scenario
    prefix: Prefix
    nlp: KinematicNLP
    robot: RobotModel
    refs: list[Config]  # q_1..q_D references (warm start or seed)
    p: np.ndarray
    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    warm: bool
    head: list[Config] = field(default_factory=list)  # fixed q_0.. before the free ones


def _references(scenario: Scenario, depth: int, warm_start, seed: Config | None) -> list[Config]:
    q0, o0 = initial_configuration(scenario)
    if warm_start:
        refs = [(np.asarray(q, float), np.asarray(o, float)) for q, o in warm_start][1:]
    else:
        refs = []
    start = seed if seed is not None else (refs[-1] if refs else (q0, o0))
    while len(refs) < depth:
        refs.append((np.array(start[0], float), np.array(start[1], float)))
    return refs[:depth]


def build(
    scenario: Scenario,
    prefix: Prefix,
    warm_start: list[Config] | None = None,
    seed: Config | None = None,
) -> KinematicProblem:
    """Problem (8) for ``prefix``; ``warm_start``: the parent's configurations (q_0 first).

    Configurations missing from the warm start (the child's new one) start from the
    last one given, or from ``seed`` (a posture for the retry strategy).
    """
    check_sequence(prefix, scenario)
    depth = prefix.depth
    if depth < 1:
        raise SolverError("problem (8) needs a prefix of depth >= 1 (q_0 is fixed)")
    refs = _references(scenario, depth, warm_start, seed)
    head = [initial_configuration(scenario)]
    return assemble(scenario, prefix, prefix.modes, head, refs, warm=bool(warm_start))


def build_last(scenario: Scenario, prefix: Prefix, parent: list[Config]) -> KinematicProblem:
    """Problem (8) for ``prefix`` with q_0..q_{D-1} fixed at the parent's solution ``parent``.

    Only q_D is free: the depth-1 NLP with the parent's q_{D-1} in the place of q_0 and
    the modes (c_{D-1}, c_D); q_D starts from q_{D-1}. A solution is a feasible point of
    the full problem (8), so a prefix it certifies (with the re-check) is feasible.
    """
    check_sequence(prefix, scenario)
    if len(parent) != prefix.depth:
        raise SolverError(
            f"build_last needs the parent's {prefix.depth} configurations, got {len(parent)}"
        )
    head = [(np.asarray(q, float), np.asarray(o, float)) for q, o in parent]
    refs = [(head[-1][0].copy(), head[-1][1].copy())]
    nlp = get_nlp(scenario, 1, incremental=True)
    return assemble(scenario, prefix, prefix.modes[-2:], head, refs, warm=True, nlp=nlp)


def assemble(
    scenario,
    prefix,
    modes,
    head: list[Config],
    refs,
    warm: bool,
    nlp: KinematicNLP | None = None,
    touch: list[set[tuple[str, str]]] | None = None,
) -> KinematicProblem:
    """Parameters and bounds of the depth-``len(refs)`` NLP: ``head[-1]`` fixed as q_0,
    ``modes`` = (mode of ``head[-1]``, modes of the free configurations); ``touch``: the
    contacts whose collision pairs are exempt at each free configuration (default: those
    of ``modes`` at its transition)."""
    depth = len(refs)
    nlp = nlp or get_nlp(scenario, depth)
    robot = load_robot(scenario.robot.locked_joints)
    model = robot.model
    q0, o0 = head[-1]
    k = scenario.kinematic
    tc, th = table_box(scenario)
    qnom = initial_configuration(scenario)[0]
    weights = [k.w_posture, k.w_base, 0.1, k.w_goal]
    g = scenario.goal
    goal = [*g.region_x, *g.region_y, goal_centre_z(scenario)]
    touch = touch or [touching(modes[i - 1], modes[i]) for i in range(1, depth + 1)]
    pair_on = [(~exempt_pairs(scenario, robot, nlp.pairs, t)).astype(float) for t in touch]
    p = np.concatenate(
        [
            q0,
            o0,
            *[r[0] for r in refs],
            *[r[1] for r in refs],
            np.asarray(scenario.box.size) / 2,
            tc,
            th,
            qnom,
            weights,
            goal,
            *pair_on,
        ]
    )

    lbx, ubx = nlp.lbx.copy(), -nlp.lbx.copy()
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    for (a, _), (qr, _) in zip(nlp.joint_slices, refs, strict=True):
        lbx[a + 6 : a + nlp.nv] = lo - qr[7:]
        ubx[a + 6 : a + nlp.nv] = hi - qr[7:]
    lbx, ubx = (
        np.minimum(lbx, 0.0),
        np.maximum(ubx, 0.0),
    )  # a reference past a limit stays feasible-ish

    lbg, ubg = -np.inf * np.ones(nlp.ng), np.inf * np.ones(nlp.ng)
    for b in nlp.blocks:
        prev, cur = modes[b.i - 1], modes[b.i]
        s = slice(b.start, b.start + b.size)
        if b.kind == "contact" and contact_on(prev, cur, b.interface, b.partner):
            lx, ly = patch_limits(scenario, b.interface, b.partner)
            lbg[s] = [0, 0, 0, -lx, -ly, -np.inf]
            ubg[s] = [0, 0, 0, lx, ly, NORMAL_OPPOSED]
        elif b.kind == "consist" and consist_on(prev, b.interface, b.partner):
            lbg[s], ubg[s] = 0.0, 0.0
        elif b.kind == "collision":
            lbg[s] = k.collision_margin
    return KinematicProblem(
        scenario,
        prefix,
        nlp,
        robot,
        refs,
        p,
        np.zeros(nlp.nx),
        lbx,
        ubx,
        lbg,
        ubg,
        warm=warm,
        head=head,
    )
