"""Each piece module of problem (10) owns its rows and their bounds.

Built on the pieces' SX functions and the row layout only (no derivatives, no IPOPT):
the blocks of a piece tile its rows, g follows ``MODULES``, and a module's ``bounds``
touches its own rows and variables only, so the modules' bounds do not depend on the
order they are applied in.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest

from locoman.common.end_state import Arrival
from locoman.common.initial_state import initial_configuration
from locoman.common.modes import Prefix
from locoman.common.scenario_files import load_scenario
from locoman.workers.trajopt.nlp_layout import NlpIndex, row_offsets
from locoman.workers.trajopt.pieces import (
    MODULES,
    Piece,
    Pieces,
    SequenceBounds,
    build_pieces,
    hold,
)
from locoman.workers.trajopt.pieces.base import INF
from tests.common.test_modes import LIFT
from tests.workers.test_trajopt import THROW
from tests.workers.test_trajopt_sliding import PUSH

KNOTS = 4


@dataclass
class _Fns:
    """The part of ``derivatives.PieceFns`` the layout reads."""

    piece: Piece
    rows: int


@dataclass
class _Layout(NlpIndex):
    K: int
    knots: int
    pieces: Pieces
    fns: list
    nvar: int
    ng: int
    row_offset: dict


@pytest.fixture(
    scope="module", params=[("scenario1", LIFT), ("scenario2", THROW), ("table_push", PUSH)]
)
def case(request):
    return layout_case(*request.param)


def layout_case(name: str, modes) -> SimpleNamespace:
    """The pieces, the row layout and a warm start stub of scenario ``name`` for ``modes``."""
    sc = load_scenario(name)
    prefix = Prefix.parse(";".join(modes), sc)
    pcs = Pieces(sc)
    by_module = {m.__name__.rsplit(".", 1)[1]: m.build(pcs) for m in MODULES}
    fns = [_Fns(p, p.fn.size1_out(0)) for p in build_pieces(pcs)]
    fns += hold.hold_fns(fns)
    K = prefix.depth
    N = K * KNOTS
    cons = [f for f in fns if f.piece.name != "cost"]
    offsets, ng = row_offsets(cons, N)
    nvar = pcs.nx * (N + 1) + pcs.nu * N + K + pcs.nu
    tr = _Layout(K, KNOTS, pcs, fns, nvar, ng, offsets)
    q, pose = initial_configuration(sc)
    ws = SimpleNamespace(qref=np.tile(q, (N + 1, 1)), oref=np.tile(pose, (N + 1, 1)))
    return SimpleNamespace(sc=sc, prefix=prefix, pcs=pcs, by=by_module, tr=tr, ws=ws)


def _piece_rows(tr, names) -> np.ndarray:
    """Indices in g of every row of the pieces ``names``."""
    out = []
    for f in tr.fns:
        if f.piece.name in names and f.piece.name in tr.row_offset:  # not the cost
            start = tr.row_offset[f.piece.name]
            out.append(start + np.arange(f.rows * tr.instances(f.piece.over)))
    return np.concatenate(out) if out else np.zeros(0, dtype=int)


def test_blocks_tile_each_piece(case):
    """A piece's named blocks follow one another and cover exactly its output rows."""
    for pieces in case.by.values():
        for p in pieces:
            o = 0
            for start, size in p.rows.values():
                assert start == o and size > 0
                o += size
            assert o == p.fn.size1_out(0), p.name


def test_rows_follow_the_module_order(case):
    """g holds the pieces in ``MODULES`` order, the hold's copies last, no cost rows."""
    names = [f.piece.name for f in case.tr.fns if f.piece.name != "cost"]
    assert names == [
        *("dynamics", "rnea", "momentum", "contacts", "collision0", "collision1"),
        *("separation", "terminal", "dynamics_hold", "rnea_hold", "contacts_hold"),
    ]
    cons = [f for f in case.tr.fns if f.piece.name != "cost"]
    assert case.tr.ng == sum(f.rows * case.tr.instances(f.piece.over) for f in cons)


def test_each_module_bounds_only_its_own_rows(case):
    """Applied alone to unbounded rows, a module's ``bounds`` changes only its pieces' rows
    (the hold: its copies'), each to a valid range; the modules together give what each
    gives alone, in any order."""
    tr = case.tr
    alone = {}
    for m in MODULES:
        sb = SequenceBounds(tr, case.sc, case.prefix, case.ws)
        m.bounds(sb)
        key = m.__name__.rsplit(".", 1)[1]
        names = (
            {f"{n}_hold" for n in hold.HOLD_PIECES} if m is hold else {p.name for p in case.by[key]}
        )
        own = np.zeros(tr.ng, bool)
        own[_piece_rows(tr, names)] = True
        changed = np.isfinite(sb.lbg) | np.isfinite(sb.ubg)
        assert not (changed & ~own).any(), key
        assert (sb.lbg <= sb.ubg).all(), key
        alone[key] = sb
    for order in (MODULES, MODULES[::-1]):
        sb = SequenceBounds(tr, case.sc, case.prefix, case.ws)
        for m in order:
            m.bounds(sb)
        for arr in ("lbg", "ubg", "lbx", "ubx"):
            expect = np.full_like(getattr(sb, arr), -INF if arr[0] == "l" else INF)
            for one in alone.values():
                mine = getattr(one, arr)
                set_ = np.isfinite(mine)
                assert not (set_ & np.isfinite(expect) & (mine != expect)).any(), arr
                expect[set_] = mine[set_]
            np.testing.assert_array_equal(getattr(sb, arr), expect)


def test_every_sequence_switches_some_rows_of_each_piece(case):
    """Every piece has some of its rows bounded for these sequences (its ``bounds`` is
    wired in); the cost has none, nor the hold's Newton–Euler of a box that landed."""
    sb = SequenceBounds(case.tr, case.sc, case.prefix, case.ws)
    for m in MODULES:
        m.bounds(sb)
    on = np.isfinite(sb.lbg) | np.isfinite(sb.ubg)
    off = {"cost"} | ({"dynamics_hold"} if sb.how is Arrival.LANDED else set())
    for f in case.tr.fns:
        if f.piece.name not in off:
            assert on[_piece_rows(case.tr, {f.piece.name})].any(), f.piece.name
