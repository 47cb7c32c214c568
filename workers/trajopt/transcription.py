"""Multiple-shooting transcription of problem (10) for K stages of ``knots`` intervals.

Decision vector ``x = [vec(X) (nx × N+1); vec(U) (nu × N); T (K); u_hold (nu)]`` with
N = K·knots; interval i belongs to stage k(i) = i // knots and lasts dt_i = T_k / knots
[s]. ``u_hold`` is the *hold* of c_K at the last knot: the wrenches with which the
goal mode's contacts keep robot and box at rest there (``pieces.hold``: its pieces
evaluated once more on the virtual interval (x_N, x_N, u_hold)).
Parameters ``p`` (``layout.Layout.p_slices``: ``ref`` = vec(Ref) (nref × N+1), ``gp``,
``w_T``): the per-knot references
(warm start) that the tangent offsets are taken from, the scenario numbers and w_T.

The NLP is assembled from the pieces (``workers.trajopt.pieces``) mapped over intervals and
knots; its sparse Jacobian, gradient and upper-triangular Hessian of the Lagrangian
are sums of the pieces' own compiled derivatives, scattered by constant sparse
matrices, and handed to IPOPT through its ``jac_g`` / ``grad_f`` / ``hess_lag``
options (CasADi never differentiates the MX graph). One ``Transcription`` per
(scenario structure, K, knots) serves every sequence: contacts, exemptions and
disabled rows are switched through lbg/ubg and lbx/ubx only.

IPOPT keeps a row with both bounds infinite as an inequality with a free slack: two
more rows and columns of the KKT matrix that MUMPS has to order and pivot through.
A sequence switches a quarter of the rows off that way (the combos it does not use,
exempt collision groups), so each sequence is solved by the NLP restricted to its
*used* rows (``Transcription.solvers``; one IPOPT instance pair per row set, built in
~0.02 s from the same functions and cached).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from workers.trajopt.derivatives import PieceFns, piece_functions
from workers.trajopt.pieces import Pieces, build_pieces
from workers.trajopt.pieces.hold import hold_fns
from workers.trajopt.stall import StallStop

#: row sets (IPOPT instance pairs, ~35 MB each once solved) kept per transcription,
#: least recently used dropped; a pair is rebuilt in ~0.02 s
MAX_ROW_SETS = 2
#: IPOPT options of a solve that starts from a previous solution and its multipliers.
WARM_START = {
    "ipopt.warm_start_init_point": "yes",
    # 1e-5 → 1e-4 (2026-12-16, from the same phase-1 solutions): lift 79 → 47, throw 117 → 58
    "ipopt.mu_init": 1e-4,
    "ipopt.warm_start_bound_push": 1e-6,
    "ipopt.warm_start_slack_bound_push": 1e-6,
    "ipopt.warm_start_mult_bound_push": 1e-6,
    # no MC64 permutation/scaling before MUMPS' LDLᵀ: with the durations free, the
    # automatic choice made some factorisations ~5× slower (2026-12-16, from the same
    # phase-1 solutions, phase 2 with permuting_scaling 7 → 0: lift 54 iterations
    # 27.1-30.2 → 9.8-10.4 s, throw 79-83 iterations 11.0-12.0 s → 74 in 17.0 s)
    "ipopt.mumps_permuting_scaling": 0,
}


@dataclass
class Transcription:
    """A built problem-(10) NLP for K stages; see the module docstring for the layout."""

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
    _row_sets: OrderedDict = field(default_factory=OrderedDict, repr=False)

    def solvers(
        self, rows: np.ndarray, options: dict | None = None, warm_options: dict | None = None
    ) -> tuple[ca.Function, ca.Function, StallStop]:
        """(cold, warm-started) IPOPT solvers of the NLP restricted to the rows ``rows``
        (indices into the full g, increasing), the warm one with ``WARM_START``, and
        the ``stall.StallStop`` callback both report their iterates to. ``options``
        override IPOPT options of both, ``warm_options`` those of the warm one (an
        ``nlp_solvers.NlpSolver``'s).

        The restricted NLP's g, Jacobian and λ are those rows of the full ones; the
        Hessian of the Lagrangian takes λ scattered back (zero on the dropped rows),
        so it is the same problem whenever the dropped rows are unbounded.
        """
        rows = np.asarray(rows, dtype=np.int64)
        options, warm_options = dict(options or {}), dict(warm_options or {})
        key = (rows.tobytes(), tuple(sorted(options.items())), tuple(sorted(warm_options.items())))
        if key in self._row_sets:
            self._row_sets.move_to_end(key)
            return self._row_sets[key]
        n = self.nlp
        x, p = n["x"], n["p"]
        sel = rows.tolist()
        S = ca.DM(ca.Sparsity.triplet(len(sel), self.ng, list(range(len(sel))), sel), 1.0)
        g, J = n["jac_g"](x, p)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(sel))
        H = n["hess_lag"](x, p, lam_f, ca.mtimes(S.T, lam_g))
        stall = StallStop(f"stall_K{self.K}_{len(sel)}", self.nvar, len(sel), self.npar)
        opts = {
            **n["options"],
            **options,
            "iteration_callback": stall,
            **_derivatives(x, p, g[sel], J[sel, :], lam_f, lam_g, H),
        }
        nlp = {"x": x, "p": p, "f": n["f"], "g": n["g"][sel]}
        name = f"trajopt_K{self.K}"
        pair = (
            ca.nlpsol(name, "ipopt", nlp, opts),
            ca.nlpsol(f"{name}_warm", "ipopt", nlp, {**opts, **n["warm_options"], **warm_options}),
            stall,  # CasADi holds the callback by reference: it lives with the pair
        )
        self._row_sets[key] = pair
        if len(self._row_sets) > MAX_ROW_SETS:
            self._row_sets.popitem(last=False)
        return pair

    @property
    def N(self) -> int:
        return self.K * self.knots

    def instances(self, over: str) -> int:
        return {"interval": self.N, "knot": self.N + 1, "terminal": 1, "hold": 1}[over]

    # -------------------------------------------------------------- indexing
    def xcol(self, knot: int, name: str) -> np.ndarray:
        """Indices in x of a slice of knot ``knot``'s state."""
        s = self.pieces.xs(name)
        return knot * self.pieces.nx + np.arange(s.start, s.stop)

    def ucol(self, i: int, name: str, k: int = 0) -> np.ndarray:
        """Indices in x of a slice of interval ``i``'s control."""
        s = self.pieces.us(name, k)
        return self.pieces.nx * (self.N + 1) + i * self.pieces.nu + np.arange(s.start, s.stop)

    def hcol(self, name: str, k: int = 0) -> np.ndarray:
        """Indices in x of a slice of the hold's control ``u_hold``."""
        s = self.pieces.us(name, k)
        return self.nvar - self.pieces.nu + np.arange(s.start, s.stop)

    def pack(
        self, X: np.ndarray, U: np.ndarray, T: np.ndarray, hold: np.ndarray | None = None
    ) -> np.ndarray:
        """The decision vector from knot states X (N+1, nx), controls U (N, nu), T (K,) [s]
        and the hold's control (nu,) (default: zero)."""
        hold = np.zeros(self.pieces.nu) if hold is None else np.ravel(hold)
        return np.concatenate([np.ravel(X), np.ravel(U), np.ravel(T), hold])

    def hold(self, x: np.ndarray) -> np.ndarray:
        """The hold's control u_hold (nu,) of a decision vector."""
        return np.asarray(x)[self.nvar - self.pieces.nu :]

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X (N+1, nx), U (N, nu), T (K,)) of a decision vector (``pack``'s inverse)."""
        nx, nu, N = self.pieces.nx, self.pieces.nu, self.N
        X = x[: nx * (N + 1)].reshape(N + 1, nx)
        U = x[nx * (N + 1) : nx * (N + 1) + nu * N].reshape(N, nu)
        return X, U, x[self.tcol()]

    def tcol(self) -> np.ndarray:
        base = self.pieces.nx * (self.N + 1) + self.pieces.nu * self.N
        return base + np.arange(self.K)

    def grow(self, piece: str, m: int, block: str) -> np.ndarray:
        """Indices in g of row block ``block`` of instance ``m`` of ``piece``."""
        pf = next(f for f in self.fns if f.piece.name == piece)
        start, size = pf.piece.rows[block]
        single = pf.piece.over in ("terminal", "hold")
        off = self.row_offset[piece] + (0 if single else m * pf.rows)
        return off + start + np.arange(size)


def _derivatives(x, p, g, J, lam_f, lam_g, H) -> dict:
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


def _var_cols(tr_dims, var: str, m: int, hold: bool = False):
    """Global columns and chain-rule factors of a piece variable at instance m (the
    hold: xa = xb = x_N, u = u_hold, dt = T_{K-1}/knots)."""
    nx, nu, N, K, knots = tr_dims
    if hold:
        if var in ("xa", "xb"):
            return N * nx + np.arange(nx), np.ones(nx)
        if var == "u":
            return nx * (N + 1) + nu * N + K + np.arange(nu), np.ones(nu)
        return np.array([nx * (N + 1) + nu * N + K - 1]), np.array([1.0 / knots])
    if var in ("xa", "x"):
        return m * nx + np.arange(nx), np.ones(nx)
    if var == "xb":
        return (m + 1) * nx + np.arange(nx), np.ones(nx)
    if var == "u":
        return nx * (N + 1) + m * nu + np.arange(nu), np.ones(nu)
    return np.array([nx * (N + 1) + nu * N + m // knots]), np.array([1.0 / knots])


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
    N = K * knots
    nx, nu, nref = pcs.nx, pcs.nu, pcs.nref
    nvar = nx * (N + 1) + nu * N + K + nu
    ps = pcs.layout.p_slices(N)
    npar = ps["w_T"].stop
    dims = (nx, nu, N, K, knots)
    x, p = ca.MX.sym("x", nvar), ca.MX.sym("p", npar)
    X = ca.reshape(x[: nx * (N + 1)], nx, N + 1)
    U = ca.reshape(x[nx * (N + 1) : nx * (N + 1) + nu * N], nu, N)
    T = x[nvar - nu - K : nvar - nu]
    U_hold = x[nvar - nu :]
    DT = ca.horzcat(*[ca.repmat(T[k] / knots, 1, knots) for k in range(K)])
    Ref = ca.reshape(p[ps["ref"]], nref, N + 1)
    gp, w_T = p[ps["gp"]], p[ps["w_T"]]
    lam_f, lam_g_sym = ca.MX.sym("lam_f"), None
    M = {"interval": N, "knot": N + 1, "terminal": 1, "hold": 1}

    def args(pc, over):
        if over == "terminal":
            table = {"x": X[:, N], "r": Ref[:, N], "gp": gp}
        elif over == "hold":
            xn, rn = X[:, N], Ref[:, N]
            table = {"xa": xn, "xb": xn, "u": U_hold, "dt": T[K - 1] / knots}
            table.update(ra=rn, rb=rn, gp=gp)
        else:
            table = {
                "xa": X[:, :N],
                "xb": X[:, 1:],
                "u": U,
                "dt": DT,
                "x": X,
                "ra": Ref[:, :N],
                "rb": Ref[:, 1:],
                "r": Ref,
                "gp": gp,
            }
        return [table[v] for v in (*pc.vars, *pc.params)]

    cons = [f for f in fns if f.piece.name != "cost"]
    cost = next(f for f in fns if f.piece.name == "cost")
    offsets, o = {}, 0
    for f in cons:
        offsets[f.piece.name] = o
        o += f.rows * M[f.piece.over]
    ng = o
    lam_g_sym = ca.MX.sym("lam_g", ng)

    def mapped(fn, pf, extra=()):
        m = M[pf.piece.over]
        a = args(pf.piece, pf.piece.over) + list(extra)
        return ca.vec(fn(*a) if m == 1 else fn.map(m)(*a))

    def entries(pf, kind, row_of):
        """(rows, cols, factors, local index) of every local nonzero of every instance."""
        rc = pf.jac_rc if kind == "jac" else pf.hess_rc
        nnz = rc.shape[1]
        out, base = [], 0
        m_range = [N] if pf.piece.over in ("terminal", "hold") else range(M[pf.piece.over])
        hold = pf.piece.over == "hold"
        for j, m in enumerate(m_range):
            cols, facs = [], []
            for v in pf.piece.vars:
                c, fct = _var_cols(dims, v, m, hold)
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

    g = ca.vertcat(*[mapped(f.g, f) for f in cons])
    f_obj = ca.sum2(cost.g.map(N)(*args(cost.piece, "interval"))) + w_T * ca.sum1(T)
    # Jacobian of g
    jac_e, jac_local, base = [], [], 0
    for f in cons:
        ent = entries(f, "jac", lambda j, f=f: offsets[f.piece.name] + j * f.rows)
        jac_e += [(r, c, fa, li + base) for r, c, fa, li in ent]
        jac_local.append(mapped(f.jac, f))
        base += f.jac_rc.shape[1] * M[f.piece.over]
    sp_j, S_j = _scatter(jac_e, base, ng, nvar)
    J = ca.MX(sp_j, ca.mtimes(S_j, ca.vertcat(*jac_local)))
    # gradient of f (the cost piece has one row per interval)
    ge = [(c, np.zeros_like(c), fa, li) for _, c, fa, li in entries(cost, "jac", lambda j: 0)]
    sp_g, S_g = _scatter(ge, cost.jac_rc.shape[1] * N, nvar, 1)
    grad = ca.densify(ca.MX(sp_g, ca.mtimes(S_g, mapped(cost.jac, cost))))
    grad = grad + ca.vertcat(ca.MX.zeros(nvar - nu - K), w_T * ca.MX.ones(K), ca.MX.zeros(nu))
    # Hessian of the Lagrangian (upper triangle)
    hes_e, hes_local, base = [], [], 0
    for f in [*cons, cost]:
        if f is cost:
            lam = ca.repmat(lam_f, 1, N)
        else:
            m = M[f.piece.over]
            seg = lam_g_sym[offsets[f.piece.name] : offsets[f.piece.name] + f.rows * m]
            lam = ca.reshape(seg, f.rows, m)
        hes_e += [(r, c, fa, li + base) for r, c, fa, li in entries(f, "hess", None)]
        hes_local.append(mapped(f.hess, f, [lam]))
        base += f.hess_rc.shape[1] * M[f.piece.over]
    sp_h, S_h = _scatter(hes_e, base, nvar, nvar, triu=True)
    H = ca.MX(sp_h, ca.mtimes(S_h, ca.vertcat(*hes_local)))
    opts = {
        "grad_f": ca.Function("nlp_grad_f", [x, p], [f_obj, grad], ["x", "p"], ["f", "grad_f_x"]),
        "calc_lam_p": False,
        "calc_lam_x": False,
        "no_nlp_grad": True,
        "print_time": False,
        "error_on_fail": False,
        "ipopt.linear_solver": "mumps",
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.fixed_variable_treatment": "make_parameter",
    }
    opts.update(ipopt_options or {})
    nlp = {
        "x": x,
        "p": p,
        "f": f_obj,
        "g": g,
        **_derivatives(x, p, g, J, lam_f, lam_g_sym, H),
        "options": opts,
        "warm_options": {**WARM_START, **(warm_options or {})},
    }
    timing.update(
        pieces_s=t_pieces, assemble_s=time.perf_counter() - t1, build_s=time.perf_counter() - t0
    )
    residual = ca.Function("nlp_fg", [x, p], [f_obj, g], ["x", "p"], ["f", "g"])
    return Transcription(K, knots, pcs, fns, nlp, nvar, ng, npar, offsets, timing, residual)
