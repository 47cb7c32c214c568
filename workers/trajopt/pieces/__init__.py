"""The constraint pieces of problem (10), one module per constraint group.

Each module owns its rows and their bounds:

* ``build(pcs) -> list[Piece]``: its symbolic row functions (``base.Piece``: the SX
  function of one instance, its instance kind ``over`` and named row blocks);
* ``bounds(sb)``: which of its rows a sequence switches on, with what bounds, and the
  bounds of the decision variables it owns (``base.SequenceBounds``).

``MODULES`` fixes the order: the pieces' rows follow one another in g in this order
(IPOPT's iterates depend on the row order), the hold's last. Adding a constraint group
is a new module here; the transcription maps and differentiates whatever ``build``
returns.

| module | pieces | instances |
| --- | --- | --- |
| ``dynamics`` | ``dynamics``, ``rnea``, ``momentum`` | intervals; knots |
| ``contacts`` | ``contacts`` | intervals |
| ``collision`` | ``collision0``, ``collision1``, ``separation`` | knots |
| ``terminal`` | ``terminal`` | knot N |
| ``cost`` | ``cost`` (the objective, not in g) | intervals |
| ``hold`` | ``dynamics_hold``, ``rnea_hold``, ``contacts_hold`` | knot N (``u_hold``) |
"""

from __future__ import annotations

from locoman.workers.trajopt.pieces import collision, contacts, cost, dynamics, hold, terminal
from locoman.workers.trajopt.pieces.base import Piece, Pieces, SequenceBounds

#: piece modules in the order of their rows in g
MODULES = (dynamics, contacts, collision, terminal, cost, hold)


def build_pieces(pcs: Pieces) -> list[Piece]:
    """Every module's pieces, in ``MODULES`` order (the hold's are copies, ``hold.hold_fns``)."""
    return [p for m in MODULES for p in m.build(pcs)]


def set_bounds(sb: SequenceBounds) -> None:
    """Every module's bounds for the sequence of ``sb``."""
    for m in MODULES:
        m.bounds(sb)


__all__ = ["MODULES", "Piece", "Pieces", "SequenceBounds", "build_pieces", "set_bounds"]
