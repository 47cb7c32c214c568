"""The pieces of problem (10) as small CasADi SX functions, one per constraint group.

``transcription.py`` maps each piece over the intervals (or knots) of a K-stage
horizon and assembles the NLP's sparse Jacobian and Hessian from the pieces' own
derivatives, so each piece is compiled once per scenario structure (independent of
K) and small enough for gcc.

Knot state ``x`` [NX]: robot tangent offset ``dq`` [nv] from the reference ``qref``
(q = qref ⊕ dq: the base quaternion stays unit), robot velocity ``v`` [nv]
(pinocchio convention), centroidal momentum ``h`` [6], object offset ``(dp [m],
dω [rad])`` from ``oref`` (p = pref + dp, quat = quatref ⊗ exp(dω)) and object body
twist [6]. Interval control ``u`` [NU]: robot acceleration ``a`` [nv], one scaled
6-D wrench ŵ per active interface (world axes, about the interface frame origin,
exerted *on* the interface's own body; w = ``WRENCH_SCALE`` ⊙ ŵ [N, N·m]) and the
object's body acceleration [6]. Units: [m], [rad], [s], [N], [N·m].
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from common.contact_rules import combos
from common.geometry import AXIS, FACE_AXES, face_frame, passive_patch
from common.robot import CollisionModel, SymbolicModel, collision_pairs, lie, load_robot
from common.robot.body import GRAVITY
from common.scenario import Scenario
from workers.kinematic.surfaces import pose_mismatch, relative_pose, rotation_cosine
from workers.trajopt.constants import (
    FRICTION_EPS,
    GP_FIELDS,
    SOFTMIN_BETA,
    TABLE_EDGE_SAMPLES,
    TORSION,
    W_MOMENTUM,
    W_POSTURE,
    WRENCH_SCALE,
)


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
        self.combos = combos(scenario)
        self.coll = CollisionModel(self.sym)
        self.pairs = collision_pairs(spheres=self.coll.spheres)
        self.sizes = {"box_half": 3, "box_mass": 1, "box_inertia": 3, "table_c": 3,
                      "table_h": 3, "mu": len(self.combos), "patch": 2 * len(self.active),
                      "goal": 4, "mu_top": 1, "weights": 3}
        self.nx = 2 * self.nv + 18
        self.nu = self.nv + 6 * len(self.active) + 6
        self.nref = self.nq + 7
        self.ngp = sum(self.sizes.values())

    # ------------------------------------------------------------------ layout
    def xs(self, name: str) -> slice:
        """Slice of a knot state."""
        nv = self.nv
        return {"dq": slice(0, nv), "v": slice(nv, 2 * nv), "h": slice(2 * nv, 2 * nv + 6),
                "dobj": slice(2 * nv + 6, 2 * nv + 12),
                "twist": slice(2 * nv + 12, 2 * nv + 18)}[name]

    def us(self, name: str, k: int = 0) -> slice:
        """Slice of an interval control (``w``: wrench of active interface index k)."""
        nv, nw = self.nv, 6 * len(self.active)
        if name == "a":
            return slice(0, nv)
        if name == "w":
            return slice(nv + 6 * k, nv + 6 * k + 6)
        return slice(nv + nw, nv + nw + 6)  # object acceleration

    def symbols(self):
        return {"xa": ca.SX.sym("xa", self.nx), "xb": ca.SX.sym("xb", self.nx),
                "x": ca.SX.sym("x", self.nx), "u": ca.SX.sym("u", self.nu),
                "dt": ca.SX.sym("dt"), "ra": ca.SX.sym("ra", self.nref),
                "rb": ca.SX.sym("rb", self.nref), "r": ca.SX.sym("r", self.nref),
                "gp": ca.SX.sym("gp", self.ngp)}

    def split_gp(self, gp):
        out, o = {}, 0
        for name in GP_FIELDS:
            out[name] = gp[o:o + self.sizes[name]]
            o += self.sizes[name]
        return out

    def knot(self, x, ref):
        """(q [nq], object pose [7]) of a knot state and its reference."""
        q = self.sym.integrate()(ref[:self.nq], x[self.xs("dq")])
        oref, d = ref[self.nq:], x[self.xs("dobj")]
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
        return (pose[:3] + Rb @ (sign * P["box_half"][axis] * unit),
                Rb @ ca.DM(FACE_AXES[iface.face]))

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
    def _piece(name, over, vs, ps, S, rows):
        o, layout = 0, {}
        for rname, r in rows:
            layout[rname] = (o, r.shape[0])
            o += r.shape[0]
        g = ca.vertcat(*[r for _, r in rows])
        fn = ca.Function(f"to_{name}", [S[v] for v in vs] + [S[p] for p in ps], [g],
                         {"cse": True})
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
            ("int_q", ca.vertcat(qb[0:3] - qpred[0:3], rot_residual(qpred[3:7], qb[3:7]),
                                 qb[7:] - qpred[7:])),
            ("int_v", vb - xa[self.xs("v")] - dt * u[self.us("a")]),
            ("int_obj", ca.vertcat(pose_b[:3] - p_pred, rot_residual(quat_pred, pose_b[3:7]))),
            ("int_twist", tb - ta - dt * u[self.us("acc")]),
            ("centroidal", xb[self.xs("h")] - xa[self.xs("h")] - dt * ca.vertcat(F, T)),
            ("newton_euler", self._newton_euler(pose_a, ta, u[self.us("acc")], obj, P)),
        ]
        return self._piece("dynamics", "interval", ("xa", "xb", "u", "dt"), ("ra", "rb", "gp"),
                           S, rows)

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
        F, T = m * ca.DM(GRAVITY), ca.DM.zeros(3)
        for wr, pt in wrenches:
            F, T = F + wr[:3], T + wr[3:] + ca.cross(pt - pose[:3], wr[:3])
        return ca.vertcat(m * (acc[:3] + ca.cross(w, v)) - R.T @ F,
                          I @ acc[3:] + ca.cross(w, I @ w) - R.T @ T)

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
        return self._piece("rnea", "interval", ("xa", "u"), ("ra",), S,
                           [("rnea_base", tau[:6]), ("torque", tau[6:])])

    def momentum(self) -> Piece:
        """h_i = A_G(q_i) v_i at every knot [kg m/s, kg m²/s]."""
        S = self.symbols()
        q, _ = self.knot(S["x"], S["r"])
        h = self.sym.centroidal_momentum()(q, S["x"][self.xs("v")])
        return self._piece("momentum", "knot", ("x",), ("r",), S,
                           [("momentum", S["x"][self.xs("h")] - h)])

    def geometry_rows(self, k, partner, q, pose, P):
        """Contact geometry (d_z, n_x, n_y = 0; d_x, d_y in patch; n_z < 0) [m, 1]."""
        pa, Ra = self.surface(k, q, pose, P)
        pp, Rp = self.surface(partner, q, pose, P)
        d, n = Rp.T @ (pa - pp), Rp.T @ Ra[:, 2]
        return ca.vertcat(d[2], n[0], n[1], d[0], d[1], n[2])

    def contacts(self) -> Piece:
        """Per combo: sticking (relative pose kept i → i+1), geometry at i, wrench cone at i."""
        S = self.symbols()
        xa, xb, u, P = S["xa"], S["xb"], S["u"], self.split_gp(S["gp"])
        qa, pose_a = self.knot(xa, S["ra"])
        qb, pose_b = self.knot(xb, S["rb"])
        W = self.wrenches(u)
        rows = []
        for c, (k, partner) in enumerate(self.combos):
            fa, fp = self.surface(k, qa, pose_a, P), self.surface(partner, qa, pose_a, P)
            fb = self.surface(k, qb, pose_b, P), self.surface(partner, qb, pose_b, P)
            ra, rb = relative_pose(*fa, *fp), relative_pose(*fb[0], *fb[1])
            rows.append((f"stick:{c}", ca.vertcat(pose_mismatch(ra, rb), rotation_cosine(ra, rb))))
            rows.append((f"geom:{c}", self.geometry_rows(k, partner, qa, pose_a, P)))
            ki = self.active.index(k)
            rows.append((f"wrench:{c}", self._wrench_rows(W[ki], fa[1], fp[1], P["mu"][c],
                                                          P["patch"][2 * ki:2 * ki + 2])))
        return self._piece("contacts", "interval", ("xa", "xb", "u"), ("ra", "rb", "gp"), S, rows)

    @staticmethod
    def _wrench_rows(w, Ra, Rp, mu, patch):
        """Rows ≥ 0: friction cone about the partner normal, f_n, CoP x/y, torsion."""
        fp = Rp.T @ w[:3]
        fn = fp[2]
        ft = ca.sqrt(fp[0] ** 2 + fp[1] ** 2 + FRICTION_EPS**2)
        m = Ra.T @ w[3:]
        hx, hy = patch[0], patch[1]
        mut = TORSION * mu * ca.fmin(hx, hy)
        return ca.vertcat(mu * fn - ft, fn, hy * fn - m[0], hy * fn + m[0], hx * fn - m[1],
                          hx * fn + m[1], mut * fn - m[2], mut * fn + m[2])

    def collision_groups(self) -> list[tuple[tuple, np.ndarray, np.ndarray]]:
        """Pairs grouped by (kind, body groups, exemption signature): (key, pair idx, sig).

        ``sig[c]`` says whether the group touches by design when combo c is in contact
        (``common.contact_rules.exempt_pairs``), so a whole group is switched at once.
        """
        from common.contact_rules import exempt_pairs

        sig = np.array([exempt_pairs(self.scenario, self.robot, self.pairs, {cb})
                        for cb in self.combos]).T  # (pairs, combos)
        group = {sp.name: sp.group for sp in self.coll.spheres}
        keys: dict[tuple, list[int]] = {}
        for j, pr in enumerate(self.pairs):
            key = (pr.kind, group.get(pr.a, "object"), group.get(pr.b, pr.b),
                   tuple(bool(v) for v in sig[j]))
            keys.setdefault(key, []).append(j)
        return [(k, np.array(v), np.array(k[3], dtype=bool)) for k, v in keys.items()]

    def collision(self, chunk: int, n_chunks: int) -> Piece:
        """Soft-min signed distance [m] of each pair group (one chunk of the groups) at a knot.

        d_g = −logsumexp(−β d)/β ≤ min d (at most log(n)/β below it), so d_g ≥ margin
        keeps every pair of the group apart.
        """
        S = self.symbols()
        P = self.split_gp(S["gp"])
        q, pose = self.knot(S["x"], S["r"])
        groups = self.chunk_groups(chunk, n_chunks)
        idx = np.concatenate([g[1] for g in groups])
        dist = self.coll.distance_function([self.pairs[j] for j in idx], name=f"to_coll{chunk}")
        d = dist(q, pose, P["box_half"], P["table_c"], P["table_h"])
        rows, o = [], 0
        for key, members, _ in groups:
            dj = d[o:o + len(members)]
            o += len(members)
            if key[0] == "object_table":  # the table's top edges against the box faces
                dj = ca.vertcat(dj, self._table_edges_vs_box(pose, P))
            soft = -ca.logsumexp(-SOFTMIN_BETA * dj) / SOFTMIN_BETA
            rows.append(dj if dj.shape[0] == 1 else soft)
        return self._piece(f"collision{chunk}", "knot", ("x",), ("r", "gp"), S,
                           [("collision", ca.vertcat(*rows))])

    def _table_edges_vs_box(self, pose, P):
        """Signed distances [m] of points along the table's four top edges to the box."""
        from common.robot.collision import sd_point_box

        c, h = P["table_c"], P["table_h"]
        Rb = lie.quat_to_rot(pose[3:7])
        out = []
        for s in np.linspace(-1.0, 1.0, TABLE_EDGE_SAMPLES):
            for sx, sy in ((-1, s), (1, s), (s, -1), (s, 1)):
                pt = ca.vertcat(c[0] + sx * h[0], c[1] + sy * h[1], c[2] + h[2])
                out.append(sd_point_box(pt, pose[:3], Rb, P["box_half"]))
        return ca.vertcat(*out)

    def chunk_groups(self, chunk: int, n_chunks: int) -> list:
        groups = self.collision_groups()
        n = len(groups)
        return groups[chunk * n // n_chunks:(chunk + 1) * n // n_chunks]

    def terminal(self) -> Piece:
        """Knot N: geometry of c_K's contacts, goal region, landing (v_z ≤ 0, stops on top)."""
        S = self.symbols()
        x, P = S["x"], self.split_gp(S["gp"])
        q, pose = self.knot(x, S["r"])
        rows = [(f"geom:{c}", self.geometry_rows(k, p, q, pose, P))
                for c, (k, p) in enumerate(self.combos)]
        vel = lie.quat_to_rot(pose[3:7]) @ x[self.xs("twist")][:3]
        stop = ca.dot(vel[:2], vel[:2]) / (2 * P["mu_top"] * 9.81)  # horizontal speed
        lo = P["table_c"][:2] - P["table_h"][:2] + P["box_half"][:2]
        hi = P["table_c"][:2] + P["table_h"][:2] - P["box_half"][:2]
        rows += [("goal", pose[:2]),
                 ("landing", ca.vertcat(vel[2], hi[0] - pose[0] - stop, pose[0] - lo[0] - stop,
                                        hi[1] - pose[1] - stop, pose[1] - lo[1] - stop)),
                 ("spin", x[self.xs("twist")][3:])]
        return self._piece("terminal", "terminal", ("x",), ("r", "gp"), S, rows)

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
        wn = u[self.nv:self.nv + 6 * len(self.active)]
        dqj = xa[self.xs("dq")][6:]
        w_reg, w_post, w_mom = P["weights"][0], P["weights"][1], P["weights"][2]
        qa, pose_a = self.knot(xa, S["ra"])
        F, T, _ = self._external_wrench(qa, pose_a, self.wrenches(u), P)
        e = (xb[self.xs("h")] - xa[self.xs("h")]) / dt - ca.vertcat(F, T)
        s = 1e-3 * self.robot.mass * float(np.linalg.norm(GRAVITY))
        c = w_reg * dt * (ca.dot(a, a) / 100 + ca.dot(wn, wn) + ca.dot(acc, acc) / 100) \
            + w_post * ca.dot(dqj, dqj) + w_mom * dt * ca.dot(e, e) / s ** 2
        return self._piece("cost", "interval", ("xa", "xb", "u", "dt"), ("ra", "gp"), S,
                           [("cost", c)])

    # ------------------------------------------------------------------ numbers
    def global_params(self, scenario: Scenario) -> np.ndarray:
        """Numeric ``gp`` of a scenario: sizes [m], box mass [kg] / inertia, μ, patches, goal."""
        b, t, ts = scenario.box, scenario.table, scenario.trajopt
        half = np.asarray(b.size) / 2
        mu = [scenario.interface(p).friction for _, p in self.combos]
        patch = []
        for name in self.active:
            iface = scenario.interface(name)
            if iface.patch is not None:
                patch += list(iface.patch)
            elif iface.body == "object":
                patch += list(face_frame(iface.face, half)[2])
            else:
                patch += list(passive_patch(scenario, iface))
        g = scenario.goal
        return np.concatenate([
            half, [b.mass], list(b.inertia), [*t.center_xy, t.top / 2], np.array(t.size) / 2,
            mu, patch, [*g.region_x, *g.region_y], [scenario.interface(g.partner).friction],
            [ts.w_regularisation, W_POSTURE, W_MOMENTUM],
        ]).astype(float)
