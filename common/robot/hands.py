"""The G1 rubber hand's flat palm face, measured from its mesh (sizes the palm patch).

The palm of ``left_rubber_hand`` faces −y of its link frame (``right_rubber_hand``:
+y). ``flat_face`` takes the mesh triangles whose outward normal is within
``max_tilt`` of that direction and whose centroids lie on the palm plateau (|y| in
``depth``), samples them uniformly by area, and returns the face's area and the
rectangle spanning the ``percentile``–(100 − percentile) range of those samples in
the link's x and z: a conservative flat patch (measured here: x 0.012…0.079 m,
z −0.022…0.022 m of the left hand, x 0.015…0.079 m of the right; area 38 cm²). The
palm contact frames and patches (``loading.PALM_*``, the scenarios' ``patch``) are
the rectangle inside both: x 0.015…0.078 m, |z| ≤ 0.021 m (centre x = 0.0465 m,
half extents 0.0315 × 0.021 m, 6.3 × 4.2 cm).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class FlatFace:
    """Palm plateau of a hand mesh, in the hand link's frame [m, m²]."""

    area: float
    x: tuple[float, float]  # percentile range along the link's x
    z: tuple[float, float]  # percentile range along the link's z
    y: float  # mean offset of the plateau along the link's y


def mesh_path(hand: str) -> Path:
    """The STL of ``left_rubber_hand`` / ``right_rubber_hand`` in example-robot-data."""
    from locoman.common.robot.loading import urdf_path

    return urdf_path().parents[1] / "meshes" / f"{hand}.STL"


def flat_face(
    hand: str,
    depth: tuple[float, float] = (0.0085, 0.016),
    max_tilt_deg: float = 15.0,
    percentile: float = 10.0,
    seed: int = 0,
) -> FlatFace:
    """Measure the flat palm face of ``hand`` (see the module docstring)."""
    import coal

    bvh = coal.MeshLoader().load(str(mesh_path(hand)), np.ones(3))
    V = np.asarray(bvh.vertices())
    T = np.array([[bvh.tri_indices(i)[j] for j in range(3)] for i in range(bvh.num_tris)])
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    cross = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(2.0 * area, 1e-15)[:, None]
    sign = -1.0 if hand.startswith("left") else 1.0
    centre = (a + b + c) / 3.0
    off = sign * centre[:, 1]
    keep = (
        (sign * normal[:, 1] > np.cos(np.radians(max_tilt_deg)))
        & (off > depth[0])
        & (off < depth[1])
    )
    rng = np.random.default_rng(seed)
    samples = []
    for i in np.flatnonzero(keep):
        k = max(1, int(area[i] / 1e-6))  # ~1 sample per mm²
        r1, r2 = rng.random(k), rng.random(k)
        flip = r1 + r2 > 1.0
        r1[flip], r2[flip] = 1.0 - r1[flip], 1.0 - r2[flip]
        samples.append(a[i] + r1[:, None] * (b[i] - a[i]) + r2[:, None] * (c[i] - a[i]))
    pts = np.vstack(samples)
    lo, hi = percentile, 100.0 - percentile
    x = tuple(float(v) for v in np.percentile(pts[:, 0], [lo, hi]))
    z = tuple(float(v) for v in np.percentile(pts[:, 2], [lo, hi]))
    return FlatFace(
        float(area[keep].sum()), x, z, float(np.average(centre[keep, 1], weights=area[keep]))
    )
