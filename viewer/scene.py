"""The meshcat scene of a playback: static objects once, one animation per trajectory.

Everything is a meshcat command (``meshcat.commands``/``meshcat.geometry``/
``meshcat.animation`` lowered and packed with msgpack, as meshcat's own server sends
them), so the page only replays commands into meshcat's viewer. Paths:

- ``/locoman/robot/<geometry>``: the G1's decimated link meshes (sent once);
- ``/locoman/box``, ``/locoman/table``, ``/locoman/floor``;
- ``/locoman/contacts/<interface>/{point,shaft,head}``: the contact point and its force
  arrow (force exerted on the interface's own body, length ∝ |f|);
- ``/locoman/overlay/robot/<geometry>``, ``/locoman/overlay/box``: a second, translucent
  robot and box playing an overlaid trajectory (a simulation of the plan). The page's
  script makes them from the first robot's meshes (same three.js geometry, another
  material), so the meshes are still sent once.

A trajectory becomes one ``set_animation`` command: position/quaternion tracks of
every link mesh and of the box at the knots (linear interpolation, slerp), and the
contact markers per interval (held constant over the interval: discrete tracks). An
overlay adds the second robot's and box's tracks to the same command, so both play on one
clock; after the shorter one ends, its objects hold their last pose (meshcat clamps
each track at its end).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import umsgpack
from meshcat import geometry as g
from meshcat.animation import Animation, AnimationClip, AnimationTrack
from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
from meshcat.path import Path

from locoman.common.geometry import table_box
from locoman.common.trajectory import Trajectory
from locoman.viewer.forces import force_magnitudes, modes_of
from locoman.viewer.meshes import VisualRobot, trajectory_joint_names

#: Length [m] of the longest force arrow of a trajectory.
ARROW_LENGTH = 0.4
HEAD_LENGTH = 0.05
HIDDEN = 1e-4  # scale of a marker that is not shown (free interface)
DISCRETE = 2300  # THREE.InterpolateDiscrete
COLORS = (0xE6194B, 0x3CB44B, 0x4363D8, 0xF58231, 0x911EB4, 0x42D4F4, 0xF032E6, 0x9A6324)
BOX_COLOR, TABLE_COLOR, FLOOR_COLOR = 0xD08C3C, 0x8B6B4A, 0xD8D8D8
#: Tint and opacity of the overlaid (simulated) robot and box.
OVERLAY_COLOR, OVERLAY_OPACITY = 0x6F8FB8, 0.45
#: Scene path of the overlaid robot and box (under /locoman).
OVERLAY = "overlay"
#: Float32Array, as meshcat's msgpack codec tags typed arrays (meshcat.geometry).
_FLOAT32_EXT = 0x17
#: Camera position and orbit target, world frame (z up) [m]: an oblique view from the
#: robot's right side: the robot, the box and the table side by side.
CAMERA = (0.15, -2.0, 1.35)
TARGET = (0.4, 0.0, 0.9)


def _path(*parts: str) -> Path:
    return Path(("locoman", *parts))


def _pack(cmd) -> bytes:
    return umsgpack.packb(cmd.lower())


def _rgb(color) -> int:
    r, gr, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in color[:3])
    return (r << 16) | (gr << 8) | b


def interface_color(k: int) -> str:
    """CSS colour of interface column k (the same as its markers in the 3-D view)."""
    return f"#{COLORS[k % len(COLORS)]:06x}"


def scene_commands(traj: Trajectory, robot: VisualRobot) -> list[bytes]:
    """Static objects: link meshes, box, table, floor, contact markers, camera."""
    sc = traj.scenario_obj()
    cmds = []
    for mesh in robot.meshes:
        geom = g.TriangularMeshGeometry(mesh.vertices, mesh.faces)
        material = g.MeshLambertMaterial(color=_rgb(mesh.color))
        cmds.append(SetObject(geom, material, _path("robot", mesh.name)))
    cmds.append(SetObject(g.Box(sc.box.size), g.MeshLambertMaterial(color=BOX_COLOR), _path("box")))
    center, half = table_box(sc)
    table = g.MeshLambertMaterial(color=TABLE_COLOR)
    cmds.append(SetObject(g.Box(list(2 * half)), table, _path("table")))
    cmds.append(SetTransform(_translation(center), _path("table")))
    floor = g.MeshLambertMaterial(color=FLOOR_COLOR)
    cmds.append(SetObject(g.Box([20.0, 20.0, 0.01]), floor, _path("floor")))
    cmds.append(SetTransform(_translation((0.5, 0.0, -0.0051)), _path("floor")))
    for k, name in enumerate(traj.interfaces):
        # Drawn over everything (transparent objects render last, no depth test): an
        # arrow inside a leg or behind the box stays visible.
        mat = g.MeshLambertMaterial(color=COLORS[k % len(COLORS)], opacity=0.9, depthTest=False)
        cmds.append(SetObject(g.Sphere(0.018), mat, _path("contacts", name, "point")))
        cmds.append(SetObject(g.Cylinder(1.0, 0.008), mat, _path("contacts", name, "shaft")))
        head = g.Cylinder(HEAD_LENGTH, radiusTop=0.0, radiusBottom=0.022)
        cmds.append(SetObject(head, mat, _path("contacts", name, "head")))
    cmds.append(SetProperty("visible", False, Path(("Axes",))))
    cmds.append(SetTransform(_translation((0.0, 0.0, 0.001)), Path(("Grid",))))  # above the floor
    x, y, z = CAMERA
    cmds.append(
        SetProperty("position", [x, z, -y], Path(("Cameras", "default", "rotated", "<object>")))
    )
    packed = [_pack(c) for c in cmds]
    return packed + [_pack(c) for c in _first_frame(traj, robot)]


def _translation(p) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


def _first_frame(traj: Trajectory, robot: VisualRobot) -> list:
    """Poses at t = 0 (so that the page shows the start before the animation loads)."""
    q = robot.full_configuration(traj.q[:1], trajectory_joint_names(traj))[0]
    cmds = [
        SetTransform(m, _path("robot", mesh.name))
        for mesh, m in zip(robot.meshes, robot.placements(q), strict=True)
    ]
    box = pin.XYZQUATToSE3(np.asarray(traj.object_pose[0])).homogeneous
    return [*cmds, SetTransform(box, _path("box"))]


def arrow_scale(traj: Trajectory) -> float:
    """Metres of arrow per newton: the largest force of the trajectory gets ARROW_LENGTH."""
    return ARROW_LENGTH / max(float(force_magnitudes(traj).max(initial=0.0)), 1.0)


def animation_command(
    traj: Trajectory, robot: VisualRobot, overlay: Trajectory | None = None
) -> bytes:
    """One ``set_animation`` command playing ``traj`` (time in seconds, not started), and
    ``overlay`` on the translucent robot and box (``/locoman/overlay``) on the same clock.

    The overlay shows robot and box only: the force arrows are the plan's.
    """
    anim = Animation()
    anim.clips.update(_motion_clips(traj, robot, (), AnimationTrack))
    scale = arrow_scale(traj)
    for k, name in enumerate(traj.interfaces):
        for part, clip in _contact_clips(traj, k, scale).items():
            anim.clips[_path("contacts", name, part)] = clip
    if overlay is not None:
        anim.clips.update(_motion_clips(overlay, robot, (OVERLAY,), _PackedTrack))
    return _pack(SetAnimation(anim, play=False, repetitions=1))


def _motion_clips(
    traj: Trajectory, robot: VisualRobot, root: tuple[str, ...], track: type[AnimationTrack]
) -> dict[Path, AnimationClip]:
    """Pose clips of every link mesh (``root/robot/<mesh>``) and of the box (``root/box``)."""
    t = [float(x) for x in traj.t]
    q_full = robot.full_configuration(traj.q, trajectory_joint_names(traj))
    poses = np.array([robot.placements(q) for q in q_full])  # (N+1, meshes, 4, 4)
    clips = {
        _path(*root, "robot", mesh.name): _pose_clip(t, poses[:, k], track)
        for k, mesh in enumerate(robot.meshes)
    }
    boxes = np.array([pin.XYZQUATToSE3(np.asarray(p)).homogeneous for p in traj.object_pose])
    clips[_path(*root, "box")] = _pose_clip(t, boxes, track)
    return clips


def _pose_clip(
    t: list[float], mats: np.ndarray, track: type[AnimationTrack] = AnimationTrack
) -> AnimationClip:
    pos = [[float(v) for v in m[:3, 3]] for m in mats]
    quat = [[float(v) for v in pin.Quaternion(m[:3, :3]).coeffs()] for m in mats]
    return AnimationClip(
        {
            "position": track("position", "vector3", list(t), pos),
            "quaternion": track("quaternion", "quaternion", list(t), quat),
        },
        fps=1,
    )


class _PackedTrack(AnimationTrack):
    """A meshcat track sent as two float32 arrays (``times``, ``values``, which three.js's
    ``KeyframeTrack.parse`` reads as they are) instead of one ``{time, value}`` map per
    key: ~4 bytes per number instead of ~15, for the densely sampled overlay (100 Hz)."""

    __slots__ = ()

    def lower(self):
        def f32(x) -> umsgpack.Ext:
            return umsgpack.Ext(_FLOAT32_EXT, np.asarray(x, dtype="<f4").ravel().tobytes())

        return {
            "name": "." + self.name,
            "type": self.jstype,
            "times": f32(self.frames),
            "values": f32(self.values),
        }


class _DiscreteTrack(AnimationTrack):
    """A meshcat track held constant between keys (THREE.InterpolateDiscrete)."""

    __slots__ = ()

    def lower(self):
        return {**super().lower(), "interpolation": DISCRETE}


def _contact_clips(traj: Trajectory, k: int, scale: float) -> dict[str, AnimationClip]:
    """Point, shaft and head of interface k: one key per interval, plus the last knot."""
    n = traj.n_intervals
    keys = [float(x) for x in traj.t[:n]] + [float(traj.t[-1])]
    rows = list(range(n)) + [n - 1]
    name = traj.interfaces[k]
    modes = modes_of(traj)
    tracks: dict[str, dict[str, list]] = {
        p: {"position": [], "quaternion": [], "scale": []} for p in ("point", "shaft", "head")
    }
    for i in rows:
        p = np.asarray(traj.contact_points[i, k], dtype=float)
        f = np.asarray(traj.wrenches[i, k, :3], dtype=float)
        length = scale * float(np.linalg.norm(f))
        shown = length > 1e-3
        d = f / np.linalg.norm(f) if shown else np.array([0.0, 0.0, 1.0])
        quat = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d).coeffs()
        on = 1.0 if shown else HIDDEN
        touching = 1.0 if not modes[int(traj.mode_index[i])][name].free else HIDDEN
        parts = {
            "point": (p, [touching] * 3),
            "shaft": (p + d * length / 2, [on, max(length, HIDDEN), on]),
            "head": (p + d * (length + HEAD_LENGTH / 2), [on] * 3),
        }
        for part, (pos, sc) in parts.items():
            tracks[part]["position"].append([float(v) for v in pos])
            tracks[part]["quaternion"].append([float(v) for v in quat])
            tracks[part]["scale"].append([float(v) for v in sc])
    types = {"position": "vector3", "quaternion": "quaternion", "scale": "vector3"}
    return {
        part: AnimationClip(
            {prop: _DiscreteTrack(prop, types[prop], list(keys), vals) for prop, vals in d.items()},
            fps=1,
        )
        for part, d in tracks.items()
    }
