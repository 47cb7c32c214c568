"""The transcription's row-restricted NLPs: the same problem without the unbounded rows."""

from __future__ import annotations

import numpy as np
import pytest

from locoman.common.modes import Prefix
from locoman.common.scenario_files import load_scenario
from tests.common.test_modes import LIFT


@pytest.fixture(scope="module")
def lift_problem():
    from locoman.workers.kinematic import solve_prefix
    from locoman.workers.trajopt import build

    sc = load_scenario("scenario1")
    prefix = Prefix.parse(";".join(LIFT), sc)
    return build(sc, prefix, solve_prefix(sc, prefix).configurations)


def _dense(m) -> np.ndarray:
    return np.array(m.full()) if hasattr(m, "full") else np.asarray(m)


def test_restricted_nlp_has_the_full_rows_jacobian_and_hessian(lift_problem):
    """Restricted to a sequence's bounded rows, g and its Jacobian are those rows of the
    full NLP's, and the Hessian of the Lagrangian equals the full one with λ = 0 on the
    dropped rows; a sequence drops a real share of the rows."""
    tr, b = lift_problem.transcription, lift_problem.bounds
    rows = np.flatnonzero(np.isfinite(b.lbg) | np.isfinite(b.ubg))
    assert 0.1 * tr.ng < tr.ng - len(rows) < 0.5 * tr.ng
    cold, _, _ = tr.solvers(rows)
    rng = np.random.default_rng(0)
    x = b.x0 + 1e-3 * rng.standard_normal(tr.nvar)
    g_full, J_full = tr.nlp["jac_g"](x, b.p)
    g_red, J_red = cold.get_function("nlp_jac_g")(x, b.p)
    np.testing.assert_array_equal(_dense(g_red).ravel(), _dense(g_full).ravel()[rows])
    np.testing.assert_array_equal(_dense(J_red), _dense(J_full)[rows])
    lam = rng.standard_normal(len(rows))
    lam_full = np.zeros(tr.ng)
    lam_full[rows] = lam
    H_full = _dense(tr.nlp["hess_lag"](x, b.p, 0.7, lam_full))
    H_red = _dense(cold.get_function("nlp_hess_l")(x, b.p, 0.7, lam))
    np.testing.assert_allclose(H_red, H_full, rtol=0, atol=1e-12)


def test_row_sets_are_cached_and_bounded(lift_problem):
    """The same row set returns the same solver pair; at most ``MAX_ROW_SETS`` are kept,
    the least recently used dropped first."""
    from locoman.workers.trajopt import solver_cache

    tr = lift_problem.transcription
    rows = np.arange(tr.ng)
    first = tr.solvers(rows)
    assert tr.solvers(rows) is first
    for k in range(solver_cache.MAX_ROW_SETS):
        tr.solvers(np.arange(tr.ng - 1 - k))
    assert len(tr._solvers) == solver_cache.MAX_ROW_SETS
    assert tr.solvers(rows) is not first


def test_hold_rows_have_exact_derivatives(lift_problem):
    """The hold of c_K (``*_hold`` rows, on x_N, u_hold and T_{K-1}): the assembled
    Jacobian and Hessian of the Lagrangian match central finite differences."""
    tr, b = lift_problem.transcription, lift_problem.bounds
    on = np.isfinite(b.lbg) | np.isfinite(b.ubg)
    rows = np.concatenate(
        [tr.grow(f.piece.name, 0, blk) for f in tr.fns if f.piece.over == "hold"
         for blk in f.piece.rows]
    )  # fmt: skip
    rows = rows[on[rows]]
    assert len(rows) > 6
    nx, nu = tr.pieces.nx, tr.pieces.nu
    cols = np.concatenate(
        [tr.N * nx + np.arange(nx), tr.nvar - nu - 1 + np.arange(nu + 1)]
    )  # x_N, T_{K-1}, u_hold
    rng = np.random.default_rng(1)
    x = b.x0 + 1e-3 * rng.standard_normal(tr.nvar)
    lam = np.zeros(tr.ng)
    lam[rows] = rng.standard_normal(len(rows))

    import casadi as ca

    r, c = ca.DM(rows.tolist()).T, ca.DM(cols.tolist()).T

    def jac(y):
        return tr.nlp["jac_g"](y, b.p)

    def g(y):
        return np.array(jac(y)[0][r]).ravel()

    def jtl(y):
        return np.array(ca.mtimes(jac(y)[1].T, ca.DM(lam))[c]).ravel()

    J = np.array(jac(x)[1][r, c].full())
    H = tr.nlp["hess_lag"](x, b.p, 0.0, lam)[c, c].full()
    H = np.triu(H) + np.triu(H, 1).T
    eps = 1e-6
    for j, col in enumerate(cols):
        e = np.zeros(tr.nvar)
        e[col] = eps
        fd = (g(x + e) - g(x - e)) / (2 * eps)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-4, atol=1e-5)
        fd_h = (jtl(x + e) - jtl(x - e)) / (2 * eps)
        np.testing.assert_allclose(H[:, j], fd_h, rtol=1e-4, atol=1e-4)
