"""Where things are in problem (10)'s NLP vectors: decision vector x and constraints g.

Decision vector ``x = [vec(X) (nx × N+1); vec(U) (nu × N); T (K); u_hold (nu)]`` with
N = K·knots: the knot states, the interval controls, the stage durations T_k [s]
(interval i belongs to stage k(i) = i // knots and lasts dt_i = T_k / knots) and the
hold's control (``pieces.hold``). The per-knot and per-interval slices are
``layout.Layout``'s.

g is the pieces' rows (``pieces.MODULES`` order), each piece's instances one after
another: a piece over intervals has N instances, over knots N + 1, the terminal and
the hold pieces one. ``row_offsets`` places them, ``NlpIndex.grow`` finds a block.
"""

from __future__ import annotations

import numpy as np


def instances(over: str, N: int) -> int:
    """Instances of a piece over ``over`` (interval, knot, terminal, hold) for N intervals."""
    return {"interval": N, "knot": N + 1, "terminal": 1, "hold": 1}[over]


def row_offsets(fns: list, N: int) -> tuple[dict[str, int], int]:
    """First row in g of every piece of ``fns`` (``derivatives.PieceFns``, in g order)
    and the number of rows."""
    offsets, o = {}, 0
    for f in fns:
        offsets[f.piece.name] = o
        o += f.rows * instances(f.piece.over, N)
    return offsets, o


def var_cols(dims, var: str, m: int, hold: bool = False):
    """Global columns and chain-rule factors of a piece variable at instance m (the
    hold: xa = xb = x_N, u = u_hold, dt = T_{K-1}/knots); ``dims`` = (nx, nu, N, K,
    knots)."""
    nx, nu, N, K, knots = dims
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


class NlpIndex:
    """Indexing of x and g; needs ``K``, ``knots``, ``pieces`` (``pieces.Pieces``),
    ``fns``, ``nvar`` and ``row_offset`` on the object it is mixed into."""

    @property
    def N(self) -> int:
        return self.K * self.knots

    def instances(self, over: str) -> int:
        return instances(over, self.N)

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

    def tcol(self) -> np.ndarray:
        """Indices in x of the stage durations T."""
        base = self.pieces.nx * (self.N + 1) + self.pieces.nu * self.N
        return base + np.arange(self.K)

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

    def grow(self, piece: str, m: int, block: str) -> np.ndarray:
        """Indices in g of row block ``block`` of instance ``m`` of ``piece``."""
        pf = next(f for f in self.fns if f.piece.name == piece)
        start, size = pf.piece.rows[block]
        single = pf.piece.over in ("terminal", "hold")
        off = self.row_offset[piece] + (0 if single else m * pf.rows)
        return off + start + np.arange(size)
