"""The meshcat scene of a playback: static objects once, one animation per trajectory.

Everything is a meshcat command (``meshcat.commands``/``meshcat.geometry``/
``meshcat.animation`` lowered and packed with msgpack, as meshcat's own server sends
them), so the page only replays commands into meshcat's viewer. Paths:

- ``/locoman/robot/<geometry>``: the G1's decimated link meshes (sent once);
- ``/locoman/box``, ``/locoman/table``, ``/locoman/floor``;
- ``/locoman/contacts/<interface>/{point,shaft,head}``: the contact point and its force
  arrow (force exerted on the interface's own body, length ∝ |f| with one scale per
  interface kind, ``arrow_scales``: a palm's 20 N is as legible as a foot's 350 N);
  ``/locoman/contacts/<interface>/slide``: a flat white disc around the point while the
  contact slides (θ = ``slide``);
- ``/locoman/overlay/robot/<geometry>``, ``/locoman/overlay/box`` (then ``overlay1``,
  ``overlay2``, …): translucent robots and boxes playing overlaid trajectories (a
  simulation of the plan, or other solutions as ghosts). The page's script makes them
  from the first robot's meshes (same three.js geometry, another material), so the
  meshes are still sent once.

A trajectory becomes one ``set_animation`` command: position/quaternion tracks of
every link mesh and of the box at the knots (linear interpolation, slerp), and the
contact markers per interval (held constant over the interval: discrete tracks). An
overlay adds its robot's and box's tracks to the same command, so all play on one
clock; after the shorter one ends, its objects hold their last pose (meshcat clamps
each track at its end).

``scene_bounds`` is what the page's camera frames: every link mesh and the box over
every frame of every trajectory shown, and the table.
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
from locoman.viewer.forces import KINDS, force_magnitudes, interface_kind, modes_of
from locoman.viewer.meshes import VisualRobot, trajectory_joint_names

#: Length [m] that the largest force of an interface kind may reach (at most).
ARROW_LENGTH = 0.4
HEAD_LENGTH = 0.05
UP = np.array([0.0, 0.0, 1.0])
HIDDEN = 1e-4  # scale of a marker that is not shown (free interface)
SLIDE_COLOR = 0xFFFFFF  # the disc of a sliding contact
SLIDE_RADIUS = 0.035  # [m]
DISCRETE = 2300  # THREE.InterpolateDiscrete
COLORS = (0xE6194B, 0x3CB44B, 0x4363D8, 0xF58231, 0x911EB4, 0x42D4F4, 0xF032E6, 0x9A6324)
BOX_COLOR, TABLE_COLOR, FLOOR_COLOR = 0xD08C3C, 0x8B6B4A, 0xD8D8D8
#: Tints of the overlaid robots and boxes (the first: a simulation's blue-grey), and
#: their opacity.
OVERLAY_COLORS = (0x6F8FB8, 0x5FA86F, 0xC06A78, 0x9C7FC8, 0xC0A040, 0x50A8B0)
OVERLAY_COLOR, OVERLAY_OPACITY = OVERLAY_COLORS[0], 0.45
#: Scene path of the first overlaid robot and box (under /locoman).
OVERLAY = "overlay"
#: Float32Array, as meshcat's msgpack codec tags typed arrays (meshcat.geometry).
_FLOAT32_EXT = 0x17
#: Camera position and orbit target, world frame (z up) [m]: an oblique view from the
#: robot's right side and a little behind it: the robot, the box and the table side by
#: side, and the hands' sideways squeeze on the box not end-on. The page keeps this
#: direction and fits the distance and target to ``scene_bounds`` (player.js).
CAMERA = (-0.6, -2.0, 1.4)
TARGET = (0.4, 0.0, 0.9)


def _path(*parts: str) -> Path:
    return Path(("locoman", *parts))


def _pack(cmd) -> bytes:
    return umsgpack.packb(cmd.lower())


def _rgb(color) -> int:
    r, gr, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in color[:3])
    return (r << 16) | (gr << 8) | b


def overlay_root(k: int) -> str:
    """Scene path (under /locoman) of the k-th overlaid robot and box."""
    return OVERLAY if k == 0 else f"{OVERLAY}{k}"


def overlay_color(k: int) -> str:
    """CSS colour of the k-th overlaid robot and box."""
    return f"#{OVERLAY_COLORS[k % len(OVERLAY_COLORS)]:06x}"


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
        white = g.MeshLambertMaterial(color=SLIDE_COLOR, opacity=0.9, depthTest=False)
        disc = g.Cylinder(0.004, SLIDE_RADIUS)
        cmds.append(SetObject(disc, white, _path("contacts", name, "slide")))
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


#: Mantissas of the arrow scales: round numbers, at most 33 % apart (so that the largest
#: force of a kind gets at least 3/4 of ARROW_LENGTH).
NICE = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)


def _nice_ceil(x: float) -> float:
    """The smallest of NICE × 10^k that is ≥ x (x > 0)."""
    exp = float(np.floor(np.log10(x)))
    return next(m * 10.0**exp for m in NICE if m * 10.0**exp >= x * (1 - 1e-9))


def arrow_scales(traj: Trajectory) -> dict[str, float]:
    """Newtons per centimetre of arrow [N/cm] for each interface kind of ``traj`` (KINDS
    order): the kind's largest force over ARROW_LENGTH, rounded up to NICE × 10^k, so that
    the legend reads in round numbers and no arrow is longer than ARROW_LENGTH."""
    mags = force_magnitudes(traj)
    kinds = [interface_kind(traj, name) for name in traj.interfaces]
    out = {}
    for kind in KINDS:
        cols = [k for k, c in enumerate(kinds) if c == kind]
        if cols:
            largest = max(float(mags[:, cols].max(initial=0.0)), 1.0)
            out[kind] = _nice_ceil(largest / (100.0 * ARROW_LENGTH))
    return out


def scene_bounds(trajs: list[Trajectory], robot: VisualRobot) -> list[list[list[float]]]:
    """World-frame boxes [m] (lower, upper corner) that the camera frames: the robot (every
    link mesh at every frame of ``trajs``), the box (at every frame) and the table of the
    first one's scenario. Three boxes, not their union: the union's empty corners (above
    the robot's head, behind the table) would only shrink the picture."""
    robot_lo, robot_hi, box_lo, box_hi = [], [], [], []
    for traj in trajs:
        q_full = robot.full_configuration(traj.q, trajectory_joint_names(traj))
        poses = np.array([robot.placements(q) for q in q_full])  # (F, meshes, 4, 4)
        for k, mesh in enumerate(robot.meshes):
            corners = _corners(mesh.vertices.min(axis=0), mesh.vertices.max(axis=0))
            pts = poses[:, k, :3, :3] @ corners.T + poses[:, k, :3, 3:]  # (F, 3, 8)
            robot_lo.append(pts.min(axis=(0, 2)))
            robot_hi.append(pts.max(axis=(0, 2)))
        half = np.asarray(traj.scenario_obj().box.size, dtype=float) / 2
        box = _corners(-half, half)
        for pose in traj.object_pose:
            m = pin.XYZQUATToSE3(np.asarray(pose, dtype=float))
            pts = box @ m.rotation.T + m.translation
            box_lo.append(pts.min(axis=0))
            box_hi.append(pts.max(axis=0))
    center, half = table_box(trajs[0].scenario_obj())
    boxes = [
        (np.min(robot_lo, axis=0), np.max(robot_hi, axis=0)),
        (np.min(box_lo, axis=0), np.max(box_hi, axis=0)),
        (np.asarray(center) - half, np.asarray(center) + half),
    ]
    return [[[float(v) for v in lo], [float(v) for v in hi]] for lo, hi in boxes]


def _corners(lo, hi) -> np.ndarray:
    """The 8 corners (8, 3) of the axis-aligned box [lo, hi]."""
    return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                     for i in (0, 1) for j in (0, 1) for k in (0, 1)])  # fmt: skip


def animation_command(
    traj: Trajectory, robot: VisualRobot, overlays: list[Trajectory] | tuple = ()
) -> bytes:
    """One ``set_animation`` command playing ``traj`` (time in seconds, not started), and
    each of ``overlays`` on its translucent robot and box (``/locoman/overlay_root(k)``)
    on the same clock.

    The overlays show robot and box only: the force arrows are ``traj``'s.
    """
    anim = Animation()
    anim.clips.update(_motion_clips(traj, robot, (), AnimationTrack))
    scales = arrow_scales(traj)
    for k, name in enumerate(traj.interfaces):
        metres_per_newton = 0.01 / scales[interface_kind(traj, name)]
        for part, clip in _contact_clips(traj, k, metres_per_newton).items():
            anim.clips[_path("contacts", name, part)] = clip
    for k, other in enumerate(overlays):
        anim.clips.update(_motion_clips(other, robot, (overlay_root(k),), _PackedTrack))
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
    """Point, shaft, head and slide disc of interface k: one key per interval, plus the
    last knot. The disc lies in the horizontal plane (the tabletop, the floor)."""
    n = traj.n_intervals
    keys = [float(x) for x in traj.t[:n]] + [float(traj.t[-1])]
    rows = list(range(n)) + [n - 1]
    name = traj.interfaces[k]
    modes = modes_of(traj)
    tracks: dict[str, dict[str, list]] = {
        p: {"position": [], "quaternion": [], "scale": []}
        for p in ("point", "shaft", "head", "slide")
    }
    flat = [float(v) for v in pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), UP).coeffs()]
    for i in rows:
        p = np.asarray(traj.contact_points[i, k], dtype=float)
        f = np.asarray(traj.wrenches[i, k, :3], dtype=float)
        length = scale * float(np.linalg.norm(f))
        shown = length > 1e-3
        d = f / np.linalg.norm(f) if shown else np.array([0.0, 0.0, 1.0])
        quat = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d).coeffs()
        on = 1.0 if shown else HIDDEN
        st = modes[int(traj.mode_index[i])][name]
        touching = 1.0 if not st.free else HIDDEN
        sliding = 1.0 if not st.free and st.type == "slide" else HIDDEN
        parts = {
            "point": (p, [touching] * 3),
            "shaft": (p + d * length / 2, [on, max(length, HIDDEN), on]),
            "head": (p + d * (length + HEAD_LENGTH / 2), [on] * 3),
        }
        for part, (pos, sc) in parts.items():
            tracks[part]["position"].append([float(v) for v in pos])
            tracks[part]["quaternion"].append([float(v) for v in quat])
            tracks[part]["scale"].append([float(v) for v in sc])
        tracks["slide"]["position"].append([float(v) for v in p])
        tracks["slide"]["quaternion"].append(flat)
        tracks["slide"]["scale"].append([sliding] * 3)
    types = {"position": "vector3", "quaternion": "quaternion", "scale": "vector3"}
    return {
        part: AnimationClip(
            {prop: _DiscreteTrack(prop, types[prop], list(keys), vals) for prop, vals in d.items()},
            fps=1,
        )
        for part, d in tracks.items()
    }
