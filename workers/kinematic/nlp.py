"""The parametric NLP of problem (8), built once per (scenario structure, depth).

Decision variables, for each configuration q_i, i = 1..D (q_0 is fixed by x_init):
a tangent-space offset ``dq_i`` [nv] of the robot from a reference ``qref_i``
(q_i = qref_i ⊕ dq_i, so the free-flyer quaternion stays unit) and an object offset
``(dp_i [m], dω_i [rad])`` (p_i = pref_i + dp_i, quat_i = quatref_i ⊗ exp(dω_i)).
The references are the warm start (or a seed posture), so x₀ = 0.

Every constraint the scenario's interfaces could need is built once, in blocks:
``contact`` (interface k on partner P at q_i), ``consist`` (9a/9b: k keeps its
pose relative to P from q_{i-1} to q_i) and ``collision``. A prefix switches
blocks on or off through ``lbg``/``ubg`` (an off row has bounds ±inf), so one
solver serves every prefix of a depth, and both shipped scenarios (table and box
sizes are parameters).

Cost: posture regularisation of eq. (8), a small penalty on box motion between
configurations and a goal attraction ``w_goal · dist(box at q_d, X_goal)²``, so that
q_d is the prefix's closest approach to X_goal and J_kin (eq. 14) says how close
the prefix can bring the box (our addition to eq. 8; it changes no constraint).

Collision: the 710 sphere/box distances d_j are folded into 25 rows per
configuration, one per group (a limb against the box, the table or the floor;
an arm against the torso or a leg; arm against arm; leg against leg; the box against the table or
the floor), each a weighted soft minimum
``-1/k · log(ε + Σ_j w_j exp(−k d_j)) ≥ margin``. It never exceeds min_j d_j, so
the rows are conservative; the weights w_j ∈ {0, 1} are parameters that exempt
the pairs touching by design. Measured: 2046 → 288 rows for depth 3 cut IPOPT's
time per iteration from 24 ms to ~3 ms; the re-check still tests every pair.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from locoman.common.contact_rules import combos
from locoman.common.geometry import AXIS, FACE_AXES
from locoman.common.robot import CollisionModel, SymbolicModel, collision_pairs, lie, load_robot
from locoman.common.robot.primitives import SOFTMIN_EPS, SOFTMIN_K, pair_groups
from locoman.common.scenario import Scenario
from locoman.workers.kinematic.surfaces import contact_residuals, pose_mismatch, relative_pose

NOBJ = 7  # object pose: position [m] (3) + quaternion x y z w (4)


@dataclass
class Block:
    """A run of constraint rows: ``kind`` ∈ {contact, consist, collision}, at config ``i``."""

    kind: str
    i: int
    interface: str | None
    partner: str | None
    start: int
    size: int


@dataclass
class KinematicNLP:
    """A built (not yet solved) problem (8) for prefixes of depth ``depth``."""

    depth: int
    nq: int
    nv: int
    nx: int
    np_: int
    ng: int
    solver: ca.Function
    configs: ca.Function  # (x, p) -> [q_1..q_D (nq×D), obj_1..obj_D (7×D)]
    blocks: list[Block]
    pairs: tuple
    groups: np.ndarray  # group index of every pair (rows of a collision block)
    lbx: np.ndarray  # base bounds (joint limits filled per solve)
    joint_slices: list[tuple[int, int]] = field(default_factory=list)  # per config: dq index range


def structure_key(scenario: Scenario, depth: int) -> tuple:
    """What the NLP's structure depends on: interfaces, allowed contacts, robot, depth."""
    ifaces = tuple((i.name, i.active, i.body, i.frame, i.face) for i in scenario.interfaces)
    allowed = tuple((k, v) for k, v in scenario.allowed.items())
    k = scenario.kinematic
    return (
        ifaces,
        allowed,
        scenario.robot.urdf,
        scenario.robot.locked_joints,
        depth,
        k.tolerance,
        k.max_iterations,
    )


def build_nlp(
    scenario: Scenario, depth: int, options: dict | None = None, pair_kinds=None
) -> KinematicNLP:
    """Build problem (8) for prefixes of ``depth`` (D free configurations)."""
    robot = load_robot(scenario.robot.locked_joints)
    sym = SymbolicModel(robot.model)
    nq, nv = robot.nq, robot.nv
    integrate = sym.integrate()
    fk = {i.frame: sym.frame_placement(i.frame) for i in scenario.interfaces if i.body == "robot"}
    coll = CollisionModel(sym)
    pairs = collision_pairs(
        **({} if pair_kinds is None else {"kinds": pair_kinds}), spheres=coll.spheres
    )
    dist = coll.distance_function(pairs)
    groups = pair_groups(pairs, coll.spheres)
    ngroups = int(groups.max()) + 1
    member = ca.DM(np.eye(ngroups)[groups].T)  # (groups × pairs) 0/1

    x = ca.SX.sym("x", depth * (nv + 6))
    q0, obj0 = ca.SX.sym("q0", nq), ca.SX.sym("obj0", NOBJ)
    qref = [ca.SX.sym(f"qref{i}", nq) for i in range(1, depth + 1)]
    oref = [ca.SX.sym(f"oref{i}", NOBJ) for i in range(1, depth + 1)]
    box_half, table_c, table_h = ca.SX.sym("box_half", 3), ca.SX.sym("tc", 3), ca.SX.sym("th", 3)
    qnom = ca.SX.sym("qnom", nq)
    w = ca.SX.sym("w", 4)  # weights: posture, base, object motion, goal attraction
    goal = ca.SX.sym("goal", 5)  # X_goal: x_lo, x_hi, y_lo, y_hi [m], centre height z [m]
    active = [ca.SX.sym(f"pairs{i}", len(pairs)) for i in range(1, depth + 1)]  # w_j of pairs
    p = ca.vertcat(q0, obj0, *qref, *oref, box_half, table_c, table_h, qnom, w, goal, *active)

    qs, objs = [q0], [obj0]
    for i in range(depth):
        xi = x[i * (nv + 6) : (i + 1) * (nv + 6)]
        qs.append(integrate(qref[i], xi[:nv]))
        r = oref[i]
        objs.append(
            ca.vertcat(r[:3] + xi[nv : nv + 3], lie.quat_mul(r[3:], lie.exp3_quat(xi[nv + 3 :])))
        )

    def surface(name: str, i: int):
        iface = scenario.interface(name)
        if iface.body == "robot":
            return fk[iface.frame](qs[i])
        if iface.body == "floor":
            return ca.DM.zeros(3), ca.DM.eye(3)
        axis, sign = AXIS[iface.face[1]], 1.0 if iface.face[0] == "+" else -1.0
        R_face = ca.DM(FACE_AXES[iface.face])
        if iface.body == "table":
            return table_c + sign * table_h[axis] * ca.DM(np.eye(3)[axis]), R_face
        Rb = lie.quat_to_rot(objs[i][3:])
        offset = sign * box_half[axis] * ca.DM(np.eye(3)[axis])
        return objs[i][:3] + Rb @ offset, Rb @ R_face

    g, blocks = [], []

    def add(kind, i, k, partner, rows):
        start = sum(b.size for b in blocks)
        blocks.append(Block(kind, i, k, partner, start, rows.shape[0]))
        g.append(rows)

    for i in range(1, depth + 1):
        for k, partner in combos(scenario):
            pa, Ra = surface(k, i)
            pp, Rp = surface(partner, i)
            eq, off, nz = contact_residuals(pa, Ra, pp, Rp)
            add("contact", i, k, partner, ca.vertcat(eq, off, nz))
            before = relative_pose(*surface(k, i - 1), *surface(partner, i - 1))
            add("consist", i, k, partner, pose_mismatch(before, relative_pose(pa, Ra, pp, Rp)))
        d = dist(qs[i], objs[i], box_half, table_c, table_h)
        terms = member @ (active[i - 1] * ca.exp(-SOFTMIN_K * d))
        add("collision", i, None, None, -ca.log(SOFTMIN_EPS + terms) / SOFTMIN_K)

    cost = 0
    for i in range(1, depth + 1):
        dj = qs[i][7:] - qnom[7:]
        dquat = lie.quat_mul(lie.quat_conj(qnom[3:7]), qs[i][3:7])
        dbase = qs[i][:3] - qnom[:3]
        cost += w[0] * ca.dot(dj, dj) + w[1] * (
            4 * ca.dot(dquat[:3], dquat[:3]) + 0.1 * ca.dot(dbase, dbase)
        )
        dobj = objs[i][:3] - objs[i - 1][:3]
        cost += w[2] * ca.dot(dobj, dobj) + 1e-6 * ca.dot(x, x)
    bx, by, bz = objs[depth][0], objs[depth][1], objs[depth][2]
    gap = ca.vertcat(
        ca.fmax(goal[0] - bx, 0),
        ca.fmax(bx - goal[1], 0),
        ca.fmax(goal[2] - by, 0),
        ca.fmax(by - goal[3], 0),
        bz - goal[4],
    )
    cost += w[3] * ca.dot(gap, gap)  # pulls the box at q_d towards X_goal (eq. 14)

    gg = ca.vertcat(*g)
    opts = ipopt_options(scenario)
    opts.update(options or {})
    solver = ca.nlpsol(f"kin{depth}", "ipopt", {"x": x, "p": p, "f": cost, "g": gg}, opts)
    configs = ca.Function("configs", [x, p], [ca.horzcat(*qs[1:]), ca.horzcat(*objs[1:])])
    lbx = -np.inf * np.ones(x.shape[0])
    slices = [(i * (nv + 6), i * (nv + 6) + nv) for i in range(depth)]
    return KinematicNLP(
        depth,
        nq,
        nv,
        x.shape[0],
        p.shape[0],
        gg.shape[0],
        solver,
        configs,
        blocks,
        pairs,
        groups,
        lbx,
        slices,
    )


def ipopt_options(scenario: Scenario) -> dict:
    """IPOPT settings of problem (8); tolerance and iteration cap from the scenario."""
    return {
        "ipopt.tol": scenario.kinematic.tolerance,
        "ipopt.max_iter": scenario.kinematic.max_iterations,
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.linear_solver": "mumps",
        "ipopt.mu_strategy": "adaptive",
        "error_on_fail": False,
    }
