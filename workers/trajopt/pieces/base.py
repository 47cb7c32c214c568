"""What every piece of problem (10) is built from and bounded with.

A *piece* is one constraint group as a small CasADi SX function
``fn(*vars, *params) → g`` with named row blocks (``Piece``); ``Pieces`` holds the
robot model, the vector layouts and the symbolic helpers (knot configuration,
interface frames, wrenches) the pieces share, and ``SequenceBounds`` the arrays and
facts of one sequence that the pieces' ``bounds`` functions fill in.

Knot state ``x`` [NX]: robot tangent offset ``dq`` [nv] from the reference ``qref``
(q = qref ⊕ dq: the base quaternion stays unit), robot velocity ``v`` [nv]
(pinocchio convention), centroidal momentum ``h`` [6], object offset ``(dp [m],
dω [rad])`` from ``oref`` (p = pref + dp, quat = quatref ⊗ exp(dω)), object body
twist [6] and the box–table separating plane (n [3], b [m], ``pieces.collision``).
Interval control ``u`` [NU]: robot acceleration ``a`` [nv], one scaled
6-D wrench ŵ per active interface (world axes, about the interface frame origin,
exerted *on* the interface's own body; w = ``WRENCH_SCALE`` ⊙ ŵ [N, N·m]) and the
object's body acceleration [6]. Units: [m], [rad], [s], [N], [N·m].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from locoman.common.end_state import Arrival, arrival
from locoman.common.geometry import AXIS, FACE_AXES
from locoman.common.modes import Prefix
from locoman.common.robot import CollisionModel, SymbolicModel, collision_pairs, lie, load_robot
from locoman.common.scenario import Scenario
from locoman.workers.trajopt.constants import WRENCH_SCALE
from locoman.workers.trajopt.layout import Layout, global_params

if TYPE_CHECKING:
    from locoman.workers.trajopt.transcription import Transcription
    from locoman.workers.trajopt.warmstart import WarmStart

INF = np.inf


@dataclass
class Piece:
    """One constraint group: ``fn(*vars, *params) → g`` with named row blocks.

    ``over`` is ``interval`` (instances i = 0..N−1), ``knot`` (i = 0..N),
    ``terminal`` (i = N) or ``hold`` (the virtual interval at knot N); ``vars`` ⊂
    {xa, xb, u, dt} or {x}; ``params`` ⊂ {ra, rb, r, gp}; ``rows`` maps a block name to
    its (first row, size) within one instance.
    """

    name: str
    over: str
    vars: tuple[str, ...]
    params: tuple[str, ...]
    fn: ca.Function
    rows: dict


class Pieces:
    """Shared model and symbolic helpers of the pieces of one scenario structure."""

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

    def global_params(self, scenario: Scenario) -> np.ndarray:
        """Numeric ``gp`` of a scenario (``layout.global_params``)."""
        return global_params(self.layout, scenario)

    # ---------------------------------------------------------------- geometry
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
        """A ``Piece`` from named row blocks ``[(block, SX column)]``, in that order."""
        o, layout = 0, {}
        for rname, r in rows:
            layout[rname] = (o, r.shape[0])
            o += r.shape[0]
        g = ca.vertcat(*[r for _, r in rows])
        fn = ca.Function(f"to_{name}", [S[v] for v in vs] + [S[p] for p in ps], [g], {"cse": True})
        return Piece(name, over, vs, ps, fn, layout)


class SequenceBounds:
    """lbx/ubx/lbg/ubg of one sequence on a transcription, filled in by the pieces.

    Every row starts unbounded (±inf: off) and every variable free; each piece's
    ``bounds(sb)`` switches on its own rows for the sequence through ``eq``/``rng``
    and sets the variables it owns. Also the facts several pieces read: ``how`` the box
    arrives, whether the robot ends ``at_rest`` and the bodies ``resting`` over the last
    interval.
    """

    def __init__(self, tr: Transcription, scenario: Scenario, prefix: Prefix, ws: WarmStart):
        self.tr, self.scenario, self.prefix, self.ws = tr, scenario, prefix, ws
        self.pcs, self.N, self.n, self.K = tr.pieces, tr.N, tr.knots, tr.K
        self.model = tr.pieces.robot.model
        self.lbx, self.ubx = np.full(tr.nvar, -INF), np.full(tr.nvar, INF)
        self.lbg, self.ubg = np.full(tr.ng, -INF), np.full(tr.ng, INF)
        self.how = arrival(prefix.modes, scenario)
        #: statics is the rule of a body at rest
        self.at_rest = scenario.goal.robot_at_rest
        #: bodies that do not move over the last interval (v_N = 0 or ν_N = 0, or fixed)
        self.resting = (
            {"floor", "table"}
            | ({"robot"} if self.at_rest else set())
            | ({"object"} if self.how is Arrival.PLACED else set())
        )

    def rows(self, piece: str, m: int, block: str) -> np.ndarray:
        """Indices in g of block ``block`` of instance ``m`` of ``piece``."""
        return self.tr.grow(piece, m, block)

    def eq(self, piece: str, m: int, block: str, value=0.0) -> None:
        """Rows of the block = ``value``."""
        r = self.rows(piece, m, block)
        self.lbg[r], self.ubg[r] = value, value

    def rng(self, piece: str, m: int, block: str, lo, hi, idx=None) -> None:
        """Rows of the block (or its rows ``idx``) within [lo, hi]."""
        r = self.rows(piece, m, block)
        r = r if idx is None else r[idx]
        self.lbg[r], self.ubg[r] = lo, hi

    def fix(self, cols: np.ndarray, value=0.0) -> None:
        """Variables ``cols`` = ``value``."""
        self.lbx[cols] = self.ubx[cols] = value
