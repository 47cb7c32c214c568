"""Multiple-shooting transcription of problem (10) for K stages of ``knots`` intervals.

The NLP is assembled from the pieces (``workers.trajopt.pieces``) mapped over
intervals and knots (the layout of x and g: ``nlp_layout``); its sparse Jacobian,
gradient and upper-triangular Hessian of the Lagrangian are sums of the pieces' own
compiled derivatives (``derivatives``), scattered by constant sparse matrices, and
handed to IPOPT through its ``jac_g`` / ``grad_f`` / ``hess_lag`` options (CasADi never
differentiates the MX graph). Parameters ``p`` (``layout.Layout.p_slices``: ``ref`` =
vec(Ref) (nref × N+1), ``gp``, ``w_T``): the per-knot references (warm start) that the
tangent offsets are taken from, the scenario numbers and w_T.

One ``Transcription`` per (scenario structure, K, knots) serves every sequence:
contacts, exemptions and disabled rows are switched through lbg/ubg and lbx/ubx only
(``problem``); each sequence is solved on its bounded rows (``solver_cache``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from locoman.workers.trajopt.derivatives import PieceFns, piece_functions
from locoman.workers.trajopt.ipopt_options import NLP_OPTIONS, WARM_START
from locoman.workers.trajopt.nlp_layout import NlpIndex, instances, row_offsets, var_cols
from locoman.workers.trajopt.pieces import Pieces, build_pieces
from locoman.workers.trajopt.pieces.hold import hold_fns
from locoman.workers.trajopt.solver_cache import SolverCache, derivative_options
from locoman.workers.trajopt.stall import StallStop


@dataclass
class Transcription(NlpIndex):
    """A built problem-(10) NLP for K stages; x and g are laid out as ``nlp_layout`` says."""

    K: int
    knots: int
    pieces: Pieces
    fns: list[PieceFns]
    nlp: dict  # x, p, f, g and the derivative functions / options the solvers are built from
    nvar: int
    ng: int
    npar: int
    row_offset: dict = field(default_factory=dict)  # piece name -> first row
    timings: dict = field(default_factory=dict)
    residual: ca.Function | None = None  # (x, p) -> (f, g), for diagnostics
    _solvers: SolverCache = field(default_factory=SolverCache, repr=False)

    def solvers(
        self, rows: np.ndarray, options: dict | None = None, warm_options: dict | None = None
    ) -> tuple[ca.Function, ca.Function, StallStop]:
        """(cold, warm-started) IPOPT solvers of the NLP restricted to the rows ``rows``
        (indices into the full g, increasing), the warm one with ``WARM_START``, and
        the ``stall.StallStop`` callback both report their iterates to. ``options``
        override IPOPT options of both, ``warm_options`` those of the warm one (an
        ``nlp_solvers.NlpSolver``'s). Cached (``solver_cache``)."""
        return self._solvers.solvers(self, rows, options, warm_options)


def _scatter(entries, n_local, nrow, ncol, triu=False):
    """Sparsity of the global matrix and the sparse DM S with global_nz = S · local_nz."""
    R = np.concatenate([e[0] for e in entries])
    C = np.concatenate([e[1] for e in entries])
    F = np.concatenate([e[2] for e in entries])
    L = np.concatenate([e[3] for e in entries])
    if triu:
        R, C = np.minimum(R, C), np.maximum(R, C)
    lin = C.astype(np.int64) * nrow + R
    uniq, inv = np.unique(lin, return_inverse=True)
    sp = ca.Sparsity.triplet(nrow, ncol, (uniq % nrow).tolist(), (uniq // nrow).tolist())
    order = np.lexsort((inv, L))  # column-major in S: by local column, then row
    S_sp = ca.Sparsity.triplet(len(uniq), n_local, inv[order].tolist(), L[order].tolist())
    return sp, ca.DM(S_sp, F[order])


def _entries(pf: PieceFns, kind: str, row_of, dims) -> list:
    """(rows, cols, factors, local index) of every local nonzero of every instance of a
    piece's Jacobian (``kind = "jac"``; ``row_of(j)``: first row of instance j) or
    Hessian (``"hess"``)."""
    nx, nu, N, K, knots = dims
    rc = pf.jac_rc if kind == "jac" else pf.hess_rc
    nnz = rc.shape[1]
    out, base = [], 0
    over = pf.piece.over
    m_range = [N] if over in ("terminal", "hold") else range(instances(over, N))
    hold = over == "hold"
    for j, m in enumerate(m_range):
        cols, facs = [], []
        for v in pf.piece.vars:
            c, fct = var_cols(dims, v, m, hold)
            cols.append(c)
            facs.append(fct)
        cols, facs = np.concatenate(cols), np.concatenate(facs)
        if kind == "jac":
            R = row_of(j) + rc[0]
            F = facs[rc[1]]
        else:
            R = cols[rc[0]]
            F = facs[rc[0]] * facs[rc[1]]
        out.append((R, cols[rc[1]], F, base + j * nnz + np.arange(nnz)))
    return out


class _Graph:
    """The MX symbols x and p of a K-stage NLP, sliced per instance for the pieces."""

    def __init__(self, pcs: Pieces, K: int, knots: int):
        N = K * knots
        nx, nu, nref = pcs.nx, pcs.nu, pcs.nref
        self.N, self.K, self.knots = N, K, knots
        self.nvar = nvar = nx * (N + 1) + nu * N + K + nu
        ps = pcs.layout.p_slices(N)
        self.npar = ps["w_T"].stop
        self.dims = (nx, nu, N, K, knots)
        self.x, self.p = x, p = ca.MX.sym("x", nvar), ca.MX.sym("p", self.npar)
        self.X = ca.reshape(x[: nx * (N + 1)], nx, N + 1)
        self.U = ca.reshape(x[nx * (N + 1) : nx * (N + 1) + nu * N], nu, N)
        self.T = T = x[nvar - nu - K : nvar - nu]
        self.U_hold = x[nvar - nu :]
        self.DT = ca.horzcat(*[ca.repmat(T[k] / knots, 1, knots) for k in range(K)])
        self.Ref = ca.reshape(p[ps["ref"]], nref, N + 1)
        self.gp, self.w_T = p[ps["gp"]], p[ps["w_T"]]

    def args(self, pc, over: str) -> list:
        """The arguments of piece ``pc`` for its instances (mapped over their columns)."""
        N, X, Ref, gp = self.N, self.X, self.Ref, self.gp
        if over == "terminal":
            table = {"x": X[:, N], "r": Ref[:, N], "gp": gp}
        elif over == "hold":
            xn, rn = X[:, N], Ref[:, N]
            table = {"xa": xn, "xb": xn, "u": self.U_hold, "dt": self.T[self.K - 1] / self.knots}
            table.update(ra=rn, rb=rn, gp=gp)
        else:
            table = {
                "xa": X[:, :N],
                "xb": X[:, 1:],
                "u": self.U,
                "dt": self.DT,
                "x": X,
                "ra": Ref[:, :N],
                "rb": Ref[:, 1:],
                "r": Ref,
                "gp": gp,
            }
        return [table[v] for v in (*pc.vars, *pc.params)]

    def mapped(self, fn, pf, extra=()):
        """``fn`` (a piece's value, Jacobian or Hessian) of every instance, stacked."""
        m = instances(pf.piece.over, self.N)
        a = self.args(pf.piece, pf.piece.over) + list(extra)
        return ca.vec(fn(*a) if m == 1 else fn.map(m)(*a))


def _jacobian(G: _Graph, cons: list, offsets: dict, ng: int):
    """The sparse Jacobian of g: the constraint pieces' local nonzeros, scattered."""
    N, jac_e, jac_local, base = G.N, [], [], 0
    for f in cons:
        ent = _entries(f, "jac", lambda j, f=f: offsets[f.piece.name] + j * f.rows, G.dims)
        jac_e += [(r, c, fa, li + base) for r, c, fa, li in ent]
        jac_local.append(G.mapped(f.jac, f))
        base += f.jac_rc.shape[1] * instances(f.piece.over, N)
    sp_j, S_j = _scatter(jac_e, base, ng, G.nvar)
    return ca.MX(sp_j, ca.mtimes(S_j, ca.vertcat(*jac_local)))


def _gradient(G: _Graph, cost: PieceFns):
    """The dense gradient of f: the cost piece (one row per interval) and w_T Σ T_k."""
    N, nvar, nu, K = G.N, G.nvar, G.dims[1], G.K
    ge = [
        (c, np.zeros_like(c), fa, li) for _, c, fa, li in _entries(cost, "jac", lambda j: 0, G.dims)
    ]
    sp_g, S_g = _scatter(ge, cost.jac_rc.shape[1] * N, nvar, 1)
    grad = ca.densify(ca.MX(sp_g, ca.mtimes(S_g, G.mapped(cost.jac, cost))))
    return grad + ca.vertcat(ca.MX.zeros(nvar - nu - K), G.w_T * ca.MX.ones(K), ca.MX.zeros(nu))


def _hessian(G: _Graph, cons: list, cost: PieceFns, offsets: dict, lam_f, lam_g):
    """The upper triangle of the Hessian of the Lagrangian λ_f f + λ_gᵀ g."""
    N, hes_e, hes_local, base = G.N, [], [], 0
    for f in [*cons, cost]:
        m = instances(f.piece.over, N)
        if f is cost:
            lam = ca.repmat(lam_f, 1, N)
        else:
            seg = lam_g[offsets[f.piece.name] : offsets[f.piece.name] + f.rows * m]
            lam = ca.reshape(seg, f.rows, m)
        hes_e += [(r, c, fa, li + base) for r, c, fa, li in _entries(f, "hess", None, G.dims)]
        hes_local.append(G.mapped(f.hess, f, [lam]))
        base += f.hess_rc.shape[1] * m
    sp_h, S_h = _scatter(hes_e, base, G.nvar, G.nvar, triu=True)
    return ca.MX(sp_h, ca.mtimes(S_h, ca.vertcat(*hes_local)))


def build_transcription(
    scenario,
    K: int,
    knots: int,
    compile_: bool = True,
    ipopt_options: dict | None = None,
    warm_options: dict | None = None,
) -> Transcription:
    """Build (or load from the disk cache) the NLP of problem (10) for K stages;
    ``warm_options`` override ``WARM_START`` in the warm-started solver (phase 2)."""
    t0 = time.perf_counter()
    pcs = Pieces(scenario)
    plist = build_pieces(pcs)
    t_pieces = time.perf_counter() - t0
    fns, timing = piece_functions(plist, compile_)
    fns += hold_fns(fns)  # the hold of c_K: the same compiled functions once more
    t1 = time.perf_counter()
    G = _Graph(pcs, K, knots)
    x, p, N = G.x, G.p, G.N
    lam_f = ca.MX.sym("lam_f")
    cons = [f for f in fns if f.piece.name != "cost"]
    cost = next(f for f in fns if f.piece.name == "cost")
    offsets, ng = row_offsets(cons, N)
    lam_g = ca.MX.sym("lam_g", ng)
    g = ca.vertcat(*[G.mapped(f.g, f) for f in cons])
    f_obj = ca.sum2(cost.g.map(N)(*G.args(cost.piece, "interval"))) + G.w_T * ca.sum1(G.T)
    J = _jacobian(G, cons, offsets, ng)
    grad = _gradient(G, cost)
    H = _hessian(G, cons, cost, offsets, lam_f, lam_g)
    grad_f = ca.Function("nlp_grad_f", [x, p], [f_obj, grad], ["x", "p"], ["f", "grad_f_x"])
    opts = {"grad_f": grad_f, **NLP_OPTIONS, **(ipopt_options or {})}
    nlp = {
        "x": x,
        "p": p,
        "f": f_obj,
        "g": g,
        **derivative_options(x, p, g, J, lam_f, lam_g, H),
        "options": opts,
        "warm_options": {**WARM_START, **(warm_options or {})},
    }
    timing.update(
        pieces_s=t_pieces, assemble_s=time.perf_counter() - t1, build_s=time.perf_counter() - t0
    )
    residual = ca.Function("nlp_fg", [x, p], [f_obj, g], ["x", "p"], ["f", "g"])
    return Transcription(K, knots, pcs, fns, nlp, G.nvar, ng, G.npar, offsets, timing, residual)
