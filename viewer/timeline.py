"""The mode timeline: one band per stage, named by the interfaces that changed into it.

Stage k (mode c_k) covers [t_start, t_end] of its knots; its name lists what changed
from c_{k-1}: ``left_hand→box_left`` (a contact made or switched), ``box_bottom→free``
(released). c_0 is ``start``; c_K, which holds at the last knot only, is a marker.
A stage with ``slide`` contacts names them too (``box_bottom slides``): there the
contact obeys Coulomb's sliding friction, not the static cone (``common.sliding``).
"""

from __future__ import annotations

from dataclasses import dataclass

from locoman.common.modes import changes
from locoman.common.trajectory import Trajectory
from locoman.viewer.forces import modes_of


@dataclass(frozen=True)
class Band:
    """One stage (or the final mode c_K, where ``start == end``)."""

    index: int
    start: float
    end: float
    changes: tuple[str, ...]
    mode: str
    sliding: tuple[str, ...] = ()  # interfaces in a ``slide`` contact during the stage

    @property
    def label(self) -> str:
        """``c1 left_hand→box_left, right_hand→box_right`` (``· box_bottom slides``)."""
        slides = "".join(f" · {name} slides" for name in self.sliding)
        return f"c{self.index} " + ", ".join(self.changes) + slides

    def to_dict(self) -> dict:
        return {
            "index": self.index,
            "start": self.start,
            "end": self.end,
            "label": self.label,
            "changes": list(self.changes),
            "mode": self.mode,
            "sliding": list(self.sliding),
        }


def bands(traj: Trajectory) -> list[Band]:
    """The K stage bands followed by the final mode's marker (K+1 entries)."""
    modes = modes_of(traj)
    out = []
    for k in range(traj.n_stages):
        knots = traj.stage_knots(k)
        out.append(
            Band(
                index=k,
                start=float(traj.t[knots[0]]),
                end=float(traj.t[knots[-1]]),
                changes=changes(modes[k - 1] if k else None, modes[k]),
                mode=traj.modes[k],
                sliding=tuple(
                    s.interface for s in modes[k].states if not s.free and s.type == "slide"
                ),
            )
        )
    end = float(traj.t[-1])
    out.append(Band(traj.n_stages, end, end, changes(modes[-2], modes[-1]), traj.modes[-1]))
    return out
