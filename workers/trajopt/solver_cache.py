"""IPOPT instances of a transcription, one pair per set of bounded rows, LRU-cached.

IPOPT keeps a row with both bounds infinite as an inequality with a free slack: two
more rows and columns of the KKT matrix that MUMPS has to order and pivot through.
A sequence switches a quarter of the rows off that way (the combos it does not use,
exempt collision groups), so each sequence is solved by the NLP restricted to its
*used* rows: g, its Jacobian and λ are those rows of the full ones, and the Hessian of
the Lagrangian takes λ scattered back (zero on the dropped rows), so it is the same
problem whenever the dropped rows are unbounded. A pair (cold, warm-started) is built
in ~0.02 s from the transcription's functions; a solved one holds ~35 MB of IPOPT's and
MUMPS' workspaces, so only the last ``MAX_ROW_SETS`` are kept.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from locoman.workers.trajopt.stall import StallStop

if TYPE_CHECKING:
    from locoman.workers.trajopt.transcription import Transcription

#: row sets (IPOPT instance pairs) kept per transcription, least recently used dropped
MAX_ROW_SETS = 2


def derivative_options(x, p, g, J, lam_f, lam_g, H) -> dict:
    """IPOPT's ``jac_g`` and ``hess_lag`` functions of (x, p) [, λ_f, λ_g] (H: upper
    triangle of the Hessian of the Lagrangian)."""
    return {
        "jac_g": ca.Function("nlp_jac_g", [x, p], [g, J], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function(
            "nlp_hess_l",
            [x, p, lam_f, lam_g],
            [H],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        ),
    }


class SolverCache:
    """The (cold, warm, ``StallStop``) triples of one transcription, by row set and options."""

    def __init__(self):
        self._sets: OrderedDict = OrderedDict()

    def __len__(self) -> int:
        return len(self._sets)

    def keys(self) -> list[tuple]:
        """(rows as int64 bytes, options, warm options) of the cached pairs, oldest first."""
        return list(self._sets)

    def solvers(
        self,
        tr: Transcription,
        rows: np.ndarray,
        options: dict | None = None,
        warm_options: dict | None = None,
    ) -> tuple[ca.Function, ca.Function, StallStop]:
        """``Transcription.solvers``: the pair of ``tr``'s NLP restricted to ``rows``."""
        rows = np.asarray(rows, dtype=np.int64)
        options, warm_options = dict(options or {}), dict(warm_options or {})
        key = (rows.tobytes(), tuple(sorted(options.items())), tuple(sorted(warm_options.items())))
        if key in self._sets:
            self._sets.move_to_end(key)
            return self._sets[key]
        n = tr.nlp
        x, p = n["x"], n["p"]
        sel = rows.tolist()
        S = ca.DM(ca.Sparsity.triplet(len(sel), tr.ng, list(range(len(sel))), sel), 1.0)
        g, J = n["jac_g"](x, p)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(sel))
        H = n["hess_lag"](x, p, lam_f, ca.mtimes(S.T, lam_g))
        stall = StallStop(f"stall_K{tr.K}_{len(sel)}", tr.nvar, len(sel), tr.npar)
        opts = {
            **n["options"],
            **options,
            "iteration_callback": stall,
            **derivative_options(x, p, g[sel], J[sel, :], lam_f, lam_g, H),
        }
        nlp = {"x": x, "p": p, "f": n["f"], "g": n["g"][sel]}
        name = f"trajopt_K{tr.K}"
        pair = (
            ca.nlpsol(name, "ipopt", nlp, opts),
            ca.nlpsol(f"{name}_warm", "ipopt", nlp, {**opts, **n["warm_options"], **warm_options}),
            stall,  # CasADi holds the callback by reference: it lives with the pair
        )
        self._sets[key] = pair
        if len(self._sets) > MAX_ROW_SETS:
            self._sets.popitem(last=False)
        return pair
