"""Named layouts of problem (10)'s vectors: knot state, interval control, parameters.

Every vector the transcription passes around is addressed by name → slice here, never
by position kept in order in several modules:

- knot state ``x`` [nx]: ``dq`` [nv], ``v`` [nv], ``h`` [6], ``dobj`` [6],
  ``twist`` [6], ``plane`` [4] (see ``pieces.base`` for their meaning);
- interval control ``u`` [nu]: ``a`` [nv], one scaled wrench ``w`` [6] per active
  interface, ``acc`` [6], ``ab`` [6] (the base acceleration of the dynamics, see
  ``pieces.dynamics``);
- scenario numbers ``gp`` [ngp]: ``GP_SIZES`` (sizes [m], masses [kg], μ, patches,
  the goal region, weights), packed by :func:`global_params`;
- NLP parameters ``p``: ``ref`` (the per-knot references, nref × (N+1), column per
  knot), ``gp`` and ``w_T`` — :meth:`Layout.p_slices`.
"""

from __future__ import annotations

import numpy as np

from locoman.common.contact_rules import combos
from locoman.common.geometry import face_frame, passive_patch
from locoman.common.scenario import Scenario
from locoman.workers.trajopt.constants import W_POSTURE

_STATE = ("dq", "v", "h", "dobj", "twist", "plane")


class Layout:
    """Sizes and name → slice maps of one scenario structure (robot, active interfaces)."""

    def __init__(self, scenario: Scenario, nq: int, nv: int):
        self.nq, self.nv = nq, nv
        self.active = scenario.active
        self.combos = combos(scenario)
        #: sizes of the scenario numbers, in their order in ``gp``
        self.gp_sizes = {
            "box_half": 3,
            "box_mass": 1,
            "box_inertia": 3,
            "table_c": 3,
            "table_h": 3,
            "mu": len(self.combos),
            "patch": 2 * len(self.active),
            "goal": 4,
            "mu_top": 1,
            "weights": 2,
        }
        sizes = dict(zip(_STATE, (nv, nv, 6, 6, 6, 4), strict=True))
        self.state = _slices(sizes)
        self.gp = _slices(self.gp_sizes)
        self.nx = sum(sizes.values())
        self.nu = nv + 6 * len(self.active) + 12
        self.nref = nq + 7
        self.ngp = sum(self.gp_sizes.values())

    def xs(self, name: str) -> slice:
        """Slice of a knot state (one of ``dq v h dobj twist plane``)."""
        try:
            return self.state[name]
        except KeyError:
            raise KeyError(f"no state slice {name!r}; valid: {', '.join(_STATE)}") from None

    def us(self, name: str, k: int = 0) -> slice:
        """Slice of an interval control (``a``, ``w`` of active interface k, ``acc``, ``ab``)."""
        nv, nw = self.nv, 6 * len(self.active)
        if name == "a":
            return slice(0, nv)
        if name == "w":
            return slice(nv + 6 * k, nv + 6 * k + 6)
        if name == "acc":
            return slice(nv + nw, nv + nw + 6)
        if name == "ab":
            return slice(nv + nw + 6, nv + nw + 12)
        raise KeyError(f"no control slice {name!r}; valid: a, w, acc, ab")

    def split_gp(self, gp) -> dict:
        """``gp`` (symbolic or numeric) as name → its entries."""
        return {name: gp[s] for name, s in self.gp.items()}

    def p_slices(self, N: int) -> dict[str, slice]:
        """Name → slice of the NLP parameter vector for N intervals."""
        return _slices({"ref": self.nref * (N + 1), "gp": self.ngp, "w_T": 1})

    def pack_p(self, N: int, ref: np.ndarray, gp: np.ndarray, w_T: float) -> np.ndarray:
        """The NLP parameters from ``ref`` (N+1, nref), ``gp`` [ngp] and w_T [1/s]."""
        s = self.p_slices(N)
        p = np.empty(s["w_T"].stop)
        p[s["ref"]] = np.asarray(ref, dtype=float).ravel()  # knot-major = column per knot
        p[s["gp"]], p[s["w_T"]] = gp, w_T
        return p


def _slices(sizes: dict[str, int]) -> dict[str, slice]:
    out, o = {}, 0
    for name, n in sizes.items():
        out[name] = slice(o, o + n)
        o += n
    return out


def global_params(layout: Layout, scenario: Scenario) -> np.ndarray:
    """Numeric ``gp`` of a scenario: sizes [m], box mass [kg] / inertia, μ, patches, goal."""
    b, t, ts = scenario.box, scenario.table, scenario.trajopt
    half = np.asarray(b.size) / 2
    patch = []
    for name in layout.active:
        iface = scenario.interface(name)
        if iface.patch is not None:
            patch += list(iface.patch)
        elif iface.body == "object":
            patch += list(face_frame(iface.face, half)[2])
        else:
            patch += list(passive_patch(scenario, iface))
    g = scenario.goal
    values = {
        "box_half": half,
        "box_mass": [b.mass],
        "box_inertia": list(b.inertia),
        "table_c": [*t.center_xy, t.top / 2],
        "table_h": np.array(t.size) / 2,
        "mu": [scenario.interface(p).friction for _, p in layout.combos],
        "patch": patch,
        "goal": [*g.region_x, *g.region_y],
        "mu_top": [scenario.interface(g.partner).friction],
        "weights": [ts.w_regularisation, W_POSTURE],
    }
    gp = np.empty(layout.ngp)
    for name, s in layout.gp.items():
        gp[s] = np.asarray(values[name], dtype=float).ravel()
    return gp
