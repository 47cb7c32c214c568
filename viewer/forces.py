"""Contact forces of a trajectory: normal and tangential parts per interface, and the kind
of each interface (feet, hands, box) that the playback scales its arrows by.

For interval i in stage k, an interface in contact in c_k has partner P; the normal
force is f_n = z_P · f (z_P the partner's outward normal, f the force exerted on the
interface's own body, so f_n ≥ 0 when pushing) and the tangential force is
|f − f_n z_P| [N]. The same convention as the validator's friction-cone check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from locoman.common.geometry import fixed_surface, object_surface
from locoman.common.modes import Mode
from locoman.common.roles import roles
from locoman.common.trajectory import Trajectory

#: Interface kinds, in legend order: the scenario's feet and hands (``common.roles``: by
#: their allowed partners) and the box's faces. Their forces differ by an order of
#: magnitude (~350 N at a foot, 5-50 N at a palm).
KINDS = ("feet", "hands", "box")


def interface_kind(traj: Trajectory, name: str) -> str:
    """``feet``, ``hands`` or ``box``: the kind of active interface ``name`` (see KINDS);
    a robot interface that is neither hand nor foot counts as a hand."""
    sc = traj.scenario_obj()
    r = roles(sc)
    if name in r.objects:
        return "box"
    return "feet" if name in r.feet else "hands"


@dataclass(frozen=True, eq=False)
class InterfaceForces:
    """Per-interval forces of one interface; NaN where it is free."""

    interface: str
    normal: np.ndarray  # (N,) [N]
    tangential: np.ndarray  # (N,) [N]
    in_contact: np.ndarray  # (N,) bool

    @property
    def ever_in_contact(self) -> bool:
        return bool(self.in_contact.any())


def modes_of(traj: Trajectory) -> tuple[Mode, ...]:
    """The file's modes c_0..c_K, parsed against its embedded scenario."""
    sc = traj.scenario_obj()
    return tuple(Mode.parse(text, sc) for text in traj.modes)


def contact_forces(traj: Trajectory) -> list[InterfaceForces]:
    """Normal and tangential force of every active interface over the N intervals."""
    sc = traj.scenario_obj()
    modes = modes_of(traj)
    out = []
    for k, name in enumerate(traj.interfaces):
        n = traj.n_intervals
        normal, tangential = np.full(n, np.nan), np.full(n, np.nan)
        contact = np.zeros(n, dtype=bool)
        for i in range(n):
            state = modes[int(traj.mode_index[i])][name]
            if state.free:
                continue
            partner = sc.interface(state.partner)
            if partner.body == "object":
                z = object_surface(sc, partner, traj.object_pose[i])[1][:, 2]
            else:
                z = fixed_surface(sc, partner)[1][:, 2]
            f = np.asarray(traj.wrenches[i, k, :3])
            fn = float(z @ f)
            normal[i], tangential[i] = fn, float(np.linalg.norm(f - fn * z))
            contact[i] = True
        out.append(InterfaceForces(name, normal, tangential, contact))
    return out


def force_magnitudes(traj: Trajectory) -> np.ndarray:
    """|f| [N] of every interval and interface, (N, n_interfaces)."""
    return np.linalg.norm(np.asarray(traj.wrenches)[:, :, :3], axis=2)
