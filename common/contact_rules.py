"""Which contacts, consistency constraints and collision pairs hold at a transition.

Shared by problem (8), problem (10) and the checkers, so that all of them agree.
q_i (i ≥ 1) is the configuration at the start of mode c_i, i.e. at the transition
c_{i-1} → c_i. There:

* (9a, 9b): every interface in contact in c_{i-1} keeps its pose relative to that
  partner from q_{i-1} to q_i (kept, released, or switched: a switch is a release
  plus a make). Sliding contacts keep only the contact itself.
* every contact of c_i holds at q_i, and so does every contact that *slides* in
  c_{i-1} (it slides on its surface up to q_i, released or not there);
* stick ↔ slide on the same partner: the contact stays on the partner's surface with
  its normal opposed at every transition (it holds at q_{i-1} and q_i); across a
  ``slide`` stage its tangential position and its turn about the normal are free,
  across a ``stick`` stage they are kept (9a). So a box that starts sliding
  (stick → slide) leaves q_i where it stuck, and one that stops (slide → stick) sticks
  wherever the slide took it;
* every collision pair keeps the margin except the pairs that touch by design
  (``touching``: the contacts of c_{i-1} and of c_i).

A contact point lies inside the partner's patch, shrunk by the contact margin and
by the circumradius of the active interface's own patch. Every contact wrench lies in
the contact wrench cone of the interface's own patch: friction cone, f_n ≥ 0, centre
of pressure inside the patch and torsion |τ_n| ≤ ``TORSION``·μ·min(h_x, h_y)·f_n.
"""

from __future__ import annotations

import math

import numpy as np

from locoman.common.geometry import fixed_surface, object_surface, passive_patch
from locoman.common.modes import Mode, Prefix
from locoman.common.robot import Pair, RobotModel
from locoman.common.scenario import Scenario

#: Torsional friction of a patch: |τ_n| ≤ TORSION · μ · min(h_x, h_y) · f_n (a uniformly
#: pressed rectangle resists at least μ f_n · 0.5 min(h) about its centre).
TORSION = 0.5


def torsion_limit(patch: tuple[float, float], mu: float, fn: float) -> float:
    """Largest torsional moment [N·m] a patch (half extents [m]) carries at normal force fn [N]."""
    return TORSION * mu * min(patch) * fn


def combos(scenario: Scenario) -> list[tuple[str, str]]:
    """Every (active interface, partner) the scenario allows, in a fixed order."""
    out: list[tuple[str, str]] = []
    for k in scenario.active:
        for partner, _ in scenario.allowed[k]:
            if (k, partner) not in out:
                out.append((k, partner))
    return out


def touching(prev: Mode, cur: Mode) -> set[tuple[str, str]]:
    """(interface, partner) pairs in contact at the transition configuration."""
    return {(s.interface, s.partner) for s in (*prev.states, *cur.states) if not s.free}


def consist_on(prev: Mode, interface: str, partner: str) -> bool:
    """(9a)/(9b) between q_{i-1} and q_i for this (interface, partner)."""
    s = prev[interface]
    return s.partner == partner and s.type == "stick"


def contact_on(prev: Mode, cur: Mode, interface: str, partner: str) -> bool:
    """The contact holds at q_i and is not already implied by (9a) from q_{i-1}: a
    contact of c_i that is not kept sticking, or one that slides in c_{i-1}."""
    s, old = cur[interface], prev[interface]
    if old.partner == partner and old.type == "slide":
        return True
    return s.partner == partner and not (old == s and s.type == "stick")


def contacts_at(prev: Mode, cur: Mode) -> list[tuple[str, str]]:
    """(interface, partner) in contact at q_i: those of c_i and those sliding in c_{i-1}."""
    out = [(s.interface, s.partner) for s in cur.states if not s.free]
    out += [
        (s.interface, s.partner)
        for s in prev.states
        if not s.free and s.type == "slide" and (s.interface, s.partner) not in out
    ]
    return out


#: plane coincidence tolerance of :func:`impossible_switches` [m, cos]
PLANE_TOL = 1e-6


def _rigid_frame(scenario: Scenario, partner: str) -> tuple[str, tuple] | None:
    """(rigid body, surface frame in that body) of a partner fixed to the world or the box."""
    iface = scenario.interface(partner)
    if iface.body == "object":
        return "object", object_surface(scenario, iface, (0, 0, 0, 0, 0, 0, 1))
    if iface.body == "robot":
        return None
    return "world", fixed_surface(scenario, iface)


def impossible_switches(scenario: Scenario, prefix: Prefix) -> list[str]:
    """Direct partner switches of ``prefix`` that no configuration satisfies.

    An interface that sticks to P in c_{i-1} and touches P' ≠ P in c_i keeps its pose
    relative to P into q_i (9a/9b) and makes contact with P' there, so at q_i its flat
    face lies on both surfaces with its normal opposed to both. For two surfaces fixed
    to the same rigid body (both static, or two faces of the box) that needs the same
    plane with the same normal: the floor and a tabletop 0.8 m above it never are. Each
    entry names the interface, the two partners and i; a necessary condition of (8),
    decided without a solve."""
    out = []
    for i in range(1, len(prefix.modes)):
        prev, cur = prefix.modes[i - 1], prefix.modes[i]
        for st in cur.states:
            old = prev[st.interface]
            if st.free or old.free or old.partner == st.partner or old.type != "stick":
                continue
            a, b = _rigid_frame(scenario, old.partner), _rigid_frame(scenario, st.partner)
            if a is None or b is None or a[0] != b[0]:
                continue
            (pa, Ra), (pb, Rb) = a[1], b[1]
            na, nb = Ra[:, 2], Rb[:, 2]
            same = float(na @ nb) >= 1.0 - PLANE_TOL and abs(float(na @ (pb - pa))) <= PLANE_TOL
            if not same:
                out.append(
                    f"{st.interface} cannot touch {old.partner} and {st.partner} at once at "
                    f"q_{i} (the switch keeps the old contact there; their planes differ)"
                )
    return out


def patch_limits(scenario: Scenario, interface: str, partner: str) -> tuple[float, float]:
    """Bounds [m] on the tangential offset of the contact point in the partner's patch."""
    hx, hy = passive_patch(scenario, scenario.interface(partner))
    own = scenario.interface(interface).patch
    shrink = scenario.kinematic.contact_margin + (math.hypot(*own) if own else 0.0)
    return max(hx - shrink, 0.0), max(hy - shrink, 0.0)


def _chain_joints(robot: RobotModel, frame: str, up: int) -> set[int]:
    model = robot.model
    j = model.frames[model.getFrameId(frame)].parentJoint
    joints = {j}
    for _ in range(up):
        j = model.parents[j]
        if j == 0:
            break
        joints.add(j)
    return joints


def exempt_pairs(
    scenario: Scenario, robot: RobotModel, pairs: tuple[Pair, ...], touch: set[tuple[str, str]]
) -> np.ndarray:
    """Boolean mask over ``pairs``: True where the pair touches by design (no margin).

    A hand on the box exempts the spheres of its hand and wrist (two joints up the
    chain) against the box; a sole on the floor exempts its foot spheres against
    the floor; the box on the floor / tabletop exempts its samples against it.
    """
    model = robot.model
    sphere_joint = {
        s.name: model.frames[model.getFrameId(s.frame)].parentJoint for s in robot.collision
    }
    mask = np.zeros(len(pairs), dtype=bool)
    for k, partner in touch:
        a, b = scenario.interface(k), scenario.interface(partner)
        if a.body == "robot":
            joints = _chain_joints(robot, a.frame, 2 if b.body == "object" else 0)
            for n, pr in enumerate(pairs):
                if pr.b == b.body and sphere_joint.get(pr.a) in joints:
                    mask[n] = True
        elif a.body == "object":
            kind = {"floor": "object_floor", "table": "object_table"}.get(b.body)
            for n, pr in enumerate(pairs):
                if pr.kind == kind:
                    mask[n] = True
    return mask
