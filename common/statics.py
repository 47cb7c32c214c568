"""Whether an object's contacts in a mode can carry its weight: a force-balance test.

Problem (8) is kinematic: it accepts a mode in which one palm alone presses a side of
a box that nothing else holds, or a box that leaves the floor with nothing touching it.
Neither can be held: the first needs a net force straight up from one contact whose
friction cone is horizontal; in the second the box starts the stage at rest (it was
sticking to the floor) and falls into the surface it rested on (the re-check of (8)
refuses that one). Problem (10) fails on the first after half a minute of work. This
module tells the first apart without a solve: ``unheld_modes`` names such modes, which
the kinematic worker refuses before solving (8) (``[solver.kinematic] statics_check``),
and the ``statics`` successor order (``coordinator.search.ordering``) tries them last.

``holds_weight(mode, scenario)``: whether the *forces* of the object's contacts in
``mode`` can sum to its weight's opposite, (0, 0, m g) (moments ignored, so this is a
necessary condition of static equilibrium, never a sufficient one). Every contact on an
object face pushes along the face's inward normal and rubs within its friction cone,
μ being the partner's ``friction`` as in the validator; the cone is replaced by the
pyramid that contains it (tangent components up to μ f_n each), so a "no" holds for the
true cone too. Normals are taken in the object's frame at its initial yaw (a rotation
about z leaves the vertical alone; the box is not assumed tilted). The test is exact for
the pyramid: e_z lies in the cone spanned by the generators iff it lies in the cone of
some three of them (Carathéodory), so every triple is tried.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

from locoman.common.geometry import FACE_AXES
from locoman.common.modes import Mode, Prefix
from locoman.common.roles import object_contacts, roles
from locoman.common.scenario import Scenario

#: a triple of generators whose determinant is below this is treated as degenerate
_DET_EPS = 1e-9
#: a barycentric weight above −this counts as non-negative
_LAMBDA_EPS = 1e-9


def holds_weight(mode: Mode, scenario: Scenario) -> bool:
    """Whether the force cones of the object's contacts in ``mode`` contain (0, 0, 1)."""
    return _holds(tuple(sorted(object_contacts(mode, scenario).faces)), scenario)


@lru_cache(maxsize=512)
def _holds(contacts: tuple[tuple[str, str], ...], scenario: Scenario) -> bool:
    if not contacts:
        return False
    gens = np.concatenate([_pyramid(face, partner, scenario) for face, partner in contacts])
    ez = np.array([0.0, 0.0, 1.0])
    for g in gens:  # a single generator along e_z
        if np.linalg.norm(np.cross(g, ez)) < _DET_EPS and g @ ez > 0:
            return True
    for trio in combinations(range(len(gens)), 3):
        m = gens[list(trio)].T
        if abs(np.linalg.det(m)) < _DET_EPS:
            continue
        if np.all(np.linalg.solve(m, ez) > -_LAMBDA_EPS):
            return True
    return False


def _pyramid(face_iface: str, partner: str, scenario: Scenario) -> np.ndarray:
    """Four generators (rows) of the force a contact on ``face_iface`` puts on the object:
    the inward normal plus ±μ along each face tangent (the pyramid containing the cone)."""
    face = scenario.interface(face_iface).face
    if face is None:
        raise ValueError(f"interface {face_iface!r} has no face")
    mu = _mu(face_iface, partner, scenario)
    R = FACE_AXES[face]
    n_in, t1, t2 = -R[:, 2], R[:, 0], R[:, 1]
    yaw = scenario.box.initial_yaw
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    rows = np.array([n_in + mu * t1, n_in - mu * t1, n_in + mu * t2, n_in - mu * t2])
    return (rows / np.linalg.norm(rows, axis=1, keepdims=True)) @ Rz.T


def _mu(face_iface: str, partner: str, scenario: Scenario) -> float:
    """μ of a contact: the passive interface's ``friction`` (the object face for a hand on
    it, the surface for the object on it), as the validator reads it."""
    r = roles(scenario)
    passive = face_iface if partner not in r.surfaces else partner
    return float(scenario.interface(passive).friction)


def unheld_modes(scenario: Scenario, prefix: Prefix) -> list[str]:
    """The modes c_i (i ≥ 1) of ``prefix`` in which the object cannot stay up, one entry
    per mode naming i:

    * it is off every support and touched, but its contacts cannot carry its weight
      (``holds_weight``): one palm alone on a side of a free box. Not a certificate: a
      contact may *accelerate* the box (a sideways shove at ≥ g/μ) for a while, so this
      is a proxy for problem (10), like (8) itself; every prefix of this kind that our
      runs sent to (10) failed there.
    * it touches nothing, right after a mode in which it rested on a support that it
      stuck to, or that nothing of the robot touched: it is at rest at the switch and
      falls straight into that support. This is the re-check's unlaunched-flight rule
      (``workers.kinematic.recheck``) applied to c_i itself rather than to its children.
    """
    out = []
    for i in range(1, len(prefix.modes)):
        cur = object_contacts(prefix.modes[i], scenario)
        if cur.supports:
            continue
        if cur.faces and not holds_weight(prefix.modes[i], scenario):
            names = ", ".join(sorted(robot for _, robot in cur.faces))
            out.append(f"c_{i}: {names} alone cannot carry the box's weight (friction cones)")
        elif not cur.faces and object_contacts(prefix.modes[i - 1], scenario).rests:
            out.append(f"c_{i}: the box leaves its support at rest with nothing on it (it falls)")
    return out
