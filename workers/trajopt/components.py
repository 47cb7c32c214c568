"""The pieces of problem (10) as small CasADi SX functions, one per constraint group.

``transcription.py`` maps each piece over the intervals (or knots) of a K-stage
horizon and assembles the NLP's sparse Jacobian and Hessian from the pieces' own
derivatives, so each piece is compiled once per scenario structure (independent of
K) and small enough for gcc.

Knot state ``x`` [NX]: robot tangent offset ``dq`` [nv] from the reference ``qref``
(q = qref ⊕ dq: the base quaternion stays unit), robot velocity ``v`` [nv]
(pinocchio convention), centroidal momentum ``h`` [6], object offset ``(dp [m],
dω [rad])`` from ``oref`` (p = pref + dp, quat = quatref ⊗ exp(dω)), object body
twist [6] and the box–table separating plane (n [3], b [m], ``collision_rows``).
Interval control ``u`` [NU]: robot acceleration ``a`` [nv], one scaled
6-D wrench ŵ per active interface (world axes, about the interface frame origin,
exerted *on* the interface's own body; w = ``WRENCH_SCALE`` ⊙ ŵ [N, N·m]) and the
object's body acceleration [6]. Units: [m], [rad], [s], [N], [N·m].
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from common.geometry import AXIS, FACE_AXES
from common.robot import CollisionModel, SymbolicModel, collision_pairs, lie, load_robot
from common.robot.body import GRAVITY
from common.scenario import Scenario
from workers.trajopt.collision_rows import (
    chunk_groups,
    collision_piece,
    separation_piece,
)
from workers.trajopt.constants import WRENCH_SCALE
from workers.trajopt.contact_rows import contacts_piece, geometry_rows
from workers.trajopt.layout import Layout, global_params


def rot_residual(quat_pred, quat):
    """2·vec(quat_predᶜ ⊗ quat) [rad]: zero iff the two rotations agree (near identity)."""
    return 2 * lie.quat_mul(lie.quat_conj(quat_pred), quat)[0:3]


@dataclass
class Piece:
    """One constraint group: ``fn(*vars, *params) → g`` with named row blocks.

    ``over`` is ``interval`` (instances i = 0..N−1), ``knot`` (i = 0..N) or
    ``terminal`` (i = N); ``vars`` ⊂ {xa, xb, u, dt} or {x}; ``params`` ⊂ {ra, rb, r, gp}.
    """

    name: str
    over: str
    vars: tuple[str, ...]
    params: tuple[str, ...]
    fn: ca.Function
    rows: dict


class Pieces:
    """Builds every piece of problem (10) for one scenario structure (sizes are parameters)."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.robot = load_robot(scenario.robot.locked_joints)
        self.sym = SymbolicModel(self.robot.model)
        self.nq, self.nv = self.robot.nq, self.robot.nv
        self.active = scenario.active
        self.coll = CollisionModel(self.sym)
        self.pairs = collision_pairs(spheres=self.coll.spheres)
        self.layout = Layout(scenario, self.nq, self.nv)
        self.combos = self.layout.combos
        self.nx, self.nu = self.layout.nx, self.layout.nu
        self.nref, self.ngp = self.layout.nref, self.layout.ngp

    # ------------------------------------------------------------------ layout
    def xs(self, name: str) -> slice:
        """Slice of a knot state (``layout.Layout.xs``)."""
        return self.layout.xs(name)

    def us(self, name: str, k: int = 0) -> slice:
        """Slice of an interval control (``layout.Layout.us``)."""
        return self.layout.us(name, k)

    def symbols(self):
        return {
            "xa": ca.SX.sym("xa", self.nx),
            "xb": ca.SX.sym("xb", self.nx),
            "x": ca.SX.sym("x", self.nx),
            "u": ca.SX.sym("u", self.nu),
            "dt": ca.SX.sym("dt"),
            "ra": ca.SX.sym("ra", self.nref),
            "rb": ca.SX.sym("rb", self.nref),
            "r": ca.SX.sym("r", self.nref),
            "gp": ca.SX.sym("gp", self.ngp),
        }

    def split_gp(self, gp) -> dict:
        return self.layout.split_gp(gp)

    def knot(self, x, ref):
        """(q [nq], object pose [7]) of a knot state and its reference."""
        q = self.sym.integrate()(ref[: self.nq], x[self.xs("dq")])
        oref, d = ref[self.nq :], x[self.xs("dobj")]
        pose = ca.vertcat(oref[:3] + d[:3], lie.quat_mul(oref[3:7], lie.exp3_quat(d[3:6])))
        return q, pose

    def surface(self, name, q, pose, P):
        """World frame (p [m], R) of an interface at (q, object pose)."""
        iface = self.scenario.interface(name)
        if iface.body == "robot":
            return self.sym.frame_placement(iface.frame)(q)
        if iface.body == "floor":
            return ca.DM.zeros(3), ca.DM.eye(3)
        axis, sign = AXIS[iface.face[1]], 1.0 if iface.face[0] == "+" else -1.0
        unit = ca.DM(np.eye(3)[axis])
        if iface.body == "table":
            return P["table_c"] + sign * P["table_h"][axis] * unit, ca.DM(FACE_AXES[iface.face])
        Rb = lie.quat_to_rot(pose[3:7])
        return (
            pose[:3] + Rb @ (sign * P["box_half"][axis] * unit),
            Rb @ ca.DM(FACE_AXES[iface.face]),
        )

    def on_object(self, name: str) -> bool:
        """Whether robot interface ``name`` touches the box (its partners are box faces).

        The reaction −w enters the box's Newton–Euler equations whenever that is so, so
        an interface may not mix box and non-box partners (raises ``ValueError``).
        """
        bodies = {self.scenario.interface(p).body for p, _ in self.scenario.allowed[name]}
        if "object" in bodies and len(bodies) > 1:
            raise ValueError(f"{name}: partners on the box and elsewhere are not supported")
        return bodies == {"object"}

    def wrenches(self, u):
        return [u[self.us("w", k)] * ca.DM(WRENCH_SCALE) for k in range(len(self.active))]

    @staticmethod
    def make_piece(name, over, vs, ps, S, rows):
        o, layout = 0, {}
        for rname, r in rows:
            layout[rname] = (o, r.shape[0])
            o += r.shape[0]
        g = ca.vertcat(*[r for _, r in rows])
        fn = ca.Function(f"to_{name}", [S[v] for v in vs] + [S[p] for p in ps], [g], {"cse": True})
        return Piece(name, over, vs, ps, fn, layout)

    # ------------------------------------------------------------------ pieces
    def dynamics(self) -> Piece:
        """Semi-implicit Euler (robot, object), centroidal balance, box Newton–Euler."""
        S, sym = self.symbols(), self.sym
        xa, xb, u, dt, P = S["xa"], S["xb"], S["u"], S["dt"], self.split_gp(S["gp"])
        qa, pose_a = self.knot(xa, S["ra"])
        qb, pose_b = self.knot(xb, S["rb"])
        vb, tb, ta = xb[self.xs("v")], xb[self.xs("twist")], xa[self.xs("twist")]
        qpred = sym.integrate()(qa, dt * vb)
        p_pred, quat_pred = lie.pose_integrate(pose_a[:3], pose_a[3:7], dt * tb)
        W = self.wrenches(u)
        F, T, obj = self._external_wrench(qa, pose_a, W, P)
        rows = [
            (
                "int_q",
                ca.vertcat(
                    qb[0:3] - qpred[0:3], rot_residual(qpred[3:7], qb[3:7]), qb[7:] - qpred[7:]
                ),
            ),
            ("int_v", vb - xa[self.xs("v")] - dt * u[self.us("a")]),
            ("int_obj", ca.vertcat(pose_b[:3] - p_pred, rot_residual(quat_pred, pose_b[3:7]))),
            ("int_twist", tb - ta - dt * u[self.us("acc")]),
            ("centroidal", (xb[self.xs("h")] - xa[self.xs("h")]) / dt - ca.vertcat(F, T)),
            ("newton_euler", self._newton_euler(pose_a, ta, u[self.us("acc")], obj, P)),
            ("box_balance", self._box_balance(pose_a, pose_b, ta, tb, dt, obj, P)),
        ]
        return self.make_piece(
            "dynamics", "interval", ("xa", "xb", "u", "dt"), ("ra", "rb", "gp"), S, rows
        )

    def _external_wrench(self, qa, pose_a, W, P):
        """Robot's total external wrench (Σf + Mg; Σ(p − c) × f + τ about the CoM) at a knot,
        and the wrenches on the box [(wrench, point)]."""
        sc, com = self.scenario, self.sym.com()(qa)
        F, T = ca.DM(self.robot.mass * GRAVITY), ca.DM.zeros(3)
        obj = []
        for k, name in enumerate(self.active):
            pk, _ = self.surface(name, qa, pose_a, P)
            if sc.interface(name).body == "robot":
                F, T = F + W[k][:3], T + W[k][3:] + ca.cross(pk - com, W[k][:3])
                if self.on_object(name):
                    obj.append((-W[k], pk))  # reaction of a hand on the box
            else:
                obj.append((W[k], pk))
        return F, T, obj

    def _newton_euler(self, pose, twist, acc, wrenches, P):
        """Body-frame Newton–Euler residual of the box [N, N·m] (eq. 10 object dynamics)."""
        m, I = P["box_mass"], ca.diag(P["box_inertia"])  # noqa: E741
        R = lie.quat_to_rot(pose[3:7])
        v, w = twist[:3], twist[3:]
        F, T = self._box_wrench(pose, wrenches, P)
        return ca.vertcat(
            m * (acc[:3] + ca.cross(w, v)) - R.T @ F, I @ acc[3:] + ca.cross(w, I @ w) - R.T @ T
        )

    @staticmethod
    def _box_wrench(pose, wrenches, P):
        """Total wrench on the box (Σf + mg [N]; Σ τ + (p − x) × f about its centre [N·m])."""
        F, T = P["box_mass"] * ca.DM(GRAVITY), ca.DM.zeros(3)
        for wr, pt in wrenches:
            F, T = F + wr[:3], T + wr[3:] + ca.cross(pt - pose[:3], wr[:3])
        return F, T

    def _box_balance(self, pose_a, pose_b, ta, tb, dt, wrenches, P):
        """Integrated momentum balance of the box over an interval, world frame [N, N·m]:
        (m(R_b v_b − R_a v_a); R_b I ω_b − R_a I ω_a)/dt − (Σf + mg; Σ τ + (p − x_a) × f)."""
        m, I = P["box_mass"], ca.diag(P["box_inertia"])  # noqa: E741
        Ra, Rb = lie.quat_to_rot(pose_a[3:7]), lie.quat_to_rot(pose_b[3:7])
        F, T = self._box_wrench(pose_a, wrenches, P)
        dp = m * (Rb @ tb[:3] - Ra @ ta[:3]) / dt
        dl = (Rb @ (I @ tb[3:]) - Ra @ (I @ ta[3:])) / dt
        return ca.vertcat(dp - F, dl - T)

    def rnea(self) -> Piece:
        """Full dynamics at knot i: τ = RNEA(q, v, a) − Σ J_kᵀ w_k; base rows 0, joints ≤ effort."""
        S, sym = self.symbols(), self.sym
        xa, u = S["xa"], S["u"]
        qa, _ = self.knot(xa, S["ra"])
        W = self.wrenches(u)
        gen = ca.DM.zeros(self.nv)
        for k, name in enumerate(self.active):
            iface = self.scenario.interface(name)
            if iface.body == "robot":
                nu = sym.frame_velocity(iface.frame)(sym.q, sym.v)
                w = ca.SX.sym("w", 6)
                jtw = ca.Function("jtw", [sym.q, w], [ca.gradient(ca.dot(w, nu), sym.v)])
                gen = gen + jtw(qa, W[k])
        tau = sym.rnea()(qa, xa[self.xs("v")], u[self.us("a")]) - gen
        return self.make_piece(
            "rnea",
            "interval",
            ("xa", "u"),
            ("ra",),
            S,
            [("rnea_base", tau[:6]), ("torque", tau[6:])],
        )

    def momentum(self) -> Piece:
        """h_i = A_G(q_i) v_i at every knot [kg m/s, kg m²/s]."""
        S = self.symbols()
        q, _ = self.knot(S["x"], S["r"])
        h = self.sym.centroidal_momentum()(q, S["x"][self.xs("v")])
        return self.make_piece(
            "momentum", "knot", ("x",), ("r",), S, [("momentum", S["x"][self.xs("h")] - h)]
        )

    def contacts(self) -> Piece:
        """Sticking, geometry and the contact wrench cone (``contact_rows``)."""
        return contacts_piece(self)

    def collision(self, chunk: int, n_chunks: int) -> Piece:
        """Soft-min distances of one chunk of the pair groups (``collision_rows``)."""
        return collision_piece(self, chunk, n_chunks)

    def separation(self) -> Piece:
        """The box–table separating plane rows (``collision_rows``)."""
        return separation_piece(self)

    def chunk_groups(self, chunk: int, n_chunks: int) -> list:
        return chunk_groups(self, chunk, n_chunks)

    def terminal(self) -> Piece:
        """Knot N: geometry of c_K's contacts, goal region, landing (v_z ≤ 0, stops on top)."""
        S = self.symbols()
        x, P = S["x"], self.split_gp(S["gp"])
        q, pose = self.knot(x, S["r"])
        rows = [
            (f"geom:{c}", geometry_rows(self, k, p, q, pose, P))
            for c, (k, p) in enumerate(self.combos)
        ]
        vel = lie.quat_to_rot(pose[3:7]) @ x[self.xs("twist")][:3]
        stop = ca.dot(vel[:2], vel[:2]) / (2 * P["mu_top"] * 9.81)  # horizontal speed
        lo = P["table_c"][:2] - P["table_h"][:2] + P["box_half"][:2]
        hi = P["table_c"][:2] + P["table_h"][:2] - P["box_half"][:2]
        rows += [
            ("goal", pose[:2]),
            (
                "landing",
                ca.vertcat(
                    vel[2],
                    hi[0] - pose[0] - stop,
                    pose[0] - lo[0] - stop,
                    hi[1] - pose[1] - stop,
                    pose[1] - lo[1] - stop,
                ),
            ),
            ("spin", x[self.xs("twist")][3:]),
        ]
        return self.make_piece("terminal", "terminal", ("x",), ("r", "gp"), S, rows)

    def cost(self) -> Piece:
        """φ of eq. (10): w_reg·dt·(|a|²/100 + |ŵ|² + |acc|²/100) + w_post·|dq_joints|²
        + w_mom·dt·|e/s|², e = Δh/dt − (Σf + Mg; Σ(p−c)×f + τ) [N, N·m], s = 1e-3·M·g.

        The last term replaces the centroidal rows as hard equalities: with the RNEA base
        rows enforced, e depends on the motion only (the two discretisations of the
        momentum balance differ by O(dt·|v|·|a|)) and its gradient vanishes at rest, so
        as an equality (or a tight range) it is degenerate and IPOPT stalls
        (docs/trajopt.md). As a penalty it keeps e well inside the validator's
        ``momentum_rate`` tolerance s.
        """
        S = self.symbols()
        xa, xb, u, dt, P = S["xa"], S["xb"], S["u"], S["dt"], self.split_gp(S["gp"])
        a, acc = u[self.us("a")], u[self.us("acc")]
        wn = u[self.nv : self.nv + 6 * len(self.active)]
        dqj = xa[self.xs("dq")][6:]
        w_reg, w_post, w_mom = P["weights"][0], P["weights"][1], P["weights"][2]
        qa, pose_a = self.knot(xa, S["ra"])
        F, T, _ = self._external_wrench(qa, pose_a, self.wrenches(u), P)
        e = (xb[self.xs("h")] - xa[self.xs("h")]) / dt - ca.vertcat(F, T)
        s = 1e-3 * self.robot.mass * float(np.linalg.norm(GRAVITY))
        c = (
            w_reg * dt * (ca.dot(a, a) / 100 + ca.dot(wn, wn) + ca.dot(acc, acc) / 100)
            + w_post * ca.dot(dqj, dqj)
            + w_mom * dt * ca.dot(e, e) / s**2
        )
        return self.make_piece(
            "cost", "interval", ("xa", "xb", "u", "dt"), ("ra", "gp"), S, [("cost", c)]
        )

    # ------------------------------------------------------------------ numbers
    def global_params(self, scenario: Scenario) -> np.ndarray:
        """Numeric ``gp`` of a scenario (``layout.global_params``)."""
        return global_params(self.layout, scenario)
