"""The MuJoCo model of a scenario, written as MJCF from the project's own description.

The robot is the pinocchio model of ``common.robot.load_robot`` (the scenario's locked
joints removed), walked joint by joint: every body's mass, CoM and inertia, every joint's
axis and limits and every actuator's effort limit are pinocchio's, so MuJoCo integrates
the same rigid-body tree the optimiser and the validator use. The collision geometry is
the URDF's (meshes as MuJoCo's convex hulls, cylinders), except the feet and hands:

- **soles**: a flat box under each ``*_ankle_roll_link`` spanning the sole mesh's
  footprint (``common.robot.loading.CONTACT_PATCHES``), in place of the URDF's four
  5 mm spheres;
- **palms**: a flat box at each palm frame spanning the rubber hand's flat face (the
  URDF gives the rubber hands no collision geometry).

The scene: the floor (plane z = 0), the table (a box standing on the floor, as in
``common.geometry.table_box``) and the box, a free body with the scenario's size, mass
and inertia. Nothing else acts: no weld, no external wrench, no actuated base; the box
is held only by contact and the robot is a free-floating body on its 29 actuators.

Contacts. The designed contacts (soles on the floor, palms on the box faces, the box on
the floor and the tabletop) are explicit pairs with the scenario's friction μ of the
partner interface and condim 4: sliding friction plus torsional friction about the
normal. Each patch is resolved by MuJoCo as several contact points (box-box, box-plane),
which carry the tipping moments as a real patch does; the torsional coefficient of every
point is the patch's torsion radius 0.5·μ·min(h_x, h_y) (``common.contact_rules``): MuJoCo
bounds each point's torsion by that coefficient times the point's normal force, so the
patch carries 0.5·μ·min(h)·f_n in all, the planner's own limit, however many points it
resolves into. Every other robot link
collides with the floor, the table and the box (default friction); the robot does not
collide with itself (the plans keep no self-collision margin either).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from locoman.common.contact_rules import TORSION
from locoman.common.geometry import table_box
from locoman.common.robot import RobotModel, load_robot
from locoman.common.scenario import Scenario

#: Integration step [s] (1 kHz: the controller runs every step).
TIMESTEP = 1e-3
#: Half thickness of the sole and palm boxes [m] (their outer face is the contact plane).
PAD_HALF_THICKNESS = 0.004
#: Friction of contacts that no scenario interface names (a knee on the table).
DEFAULT_FRICTION = 0.5
#: Contact stiffness (time constant [s], damping ratio): 5 steps, stiff but stable.
SOLREF = "0.005 1"

_SOLE_LINKS = {"left_sole": "left_ankle_roll_link", "right_sole": "right_ankle_roll_link"}
_PALM_FRAMES = ("left_palm", "right_palm")
# collision bits: links (1) touch the scene (conaffinity 1); pads collide by pairs only
_LINK = 'contype="1" conaffinity="0"'
_SCENE = 'contype="2" conaffinity="1"'
_PAD = 'contype="0" conaffinity="0"'


def _vec(x) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(x))


def _quat_wxyz(R: np.ndarray) -> str:
    q = pin.Quaternion(np.asarray(R, dtype=float))
    return _vec([q.w, q.x, q.y, q.z])


def _pose(M: pin.SE3) -> str:
    return f'pos="{_vec(M.translation)}" quat="{_quat_wxyz(M.rotation)}"'


def _axis(joint) -> np.ndarray:
    name = joint.shortname()
    fixed = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
    if name in fixed:
        return np.array(fixed[name], dtype=float)
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(joint.axis, dtype=float)
    raise ValueError(f"joint type {name} has no MuJoCo counterpart here (revolute only)")


@dataclass(frozen=True)
class SceneModel:
    """A compiled MuJoCo model of ``scenario`` and the index maps the rollout uses.

    Attributes:
        scenario: the scene.
        robot: the pinocchio robot the MJCF was written from.
        xml: the MJCF text (``locoman simulate --mjcf`` writes it).
    """

    scenario: Scenario
    robot: RobotModel
    xml: str

    @cached_property
    def model(self):
        import mujoco

        return mujoco.MjModel.from_xml_string(self.xml)

    def joint_qpos(self) -> np.ndarray:
        """MuJoCo qpos address of each pinocchio joint (pinocchio order)."""
        m = self.model
        return np.array([m.jnt_qposadr[m.joint(n).id] for n in self.robot.joint_names])

    def joint_dof(self) -> np.ndarray:
        """MuJoCo dof address of each pinocchio joint (pinocchio order)."""
        m = self.model
        return np.array([m.jnt_dofadr[m.joint(n).id] for n in self.robot.joint_names])

    def actuators(self) -> np.ndarray:
        """Actuator id of each pinocchio joint (pinocchio order)."""
        return np.array([self.model.actuator(n).id for n in self.robot.joint_names])

    def geom(self, name: str) -> int:
        return self.model.geom(name).id

    def body(self, name: str) -> int:
        return self.model.body(name).id


def _geometry(robot: RobotModel):
    from locoman.common.robot.loading import package_dir
    from locoman.common.robot.urdf import urdf_path

    return pin.buildGeomFromUrdf(
        robot.model, str(urdf_path()), pin.COLLISION, package_dirs=[str(package_dir())]
    )


def _robot_xml(robot: RobotModel, gains: dict[str, tuple[float, float]]):
    """(assets, body tree, actuators) of the robot in MJCF."""
    model = robot.model
    geoms: dict[int, list[str]] = {j: [] for j in range(model.njoints)}
    assets: list[str] = []
    for k, obj in enumerate(_geometry(robot).geometryObjects):
        frame = model.frames[obj.parentFrame].name
        if frame in _SOLE_LINKS.values():
            continue  # the sole box replaces the four contact spheres
        pose = _pose(obj.placement)
        g = obj.geometry
        kind = type(g).__name__
        if kind.startswith("BVHModel"):
            mesh = f"mesh{k}"
            scale = _vec(obj.meshScale)
            assets.append(f'<mesh name="{mesh}" file={quoteattr(obj.meshPath)} scale="{scale}"/>')
            shape = f'type="mesh" mesh="{mesh}"'
        elif kind == "Cylinder":
            shape = f'type="cylinder" size="{g.radius:.9g} {g.halfLength:.9g}"'
        elif kind == "Sphere":
            shape = f'type="sphere" size="{g.radius:.9g}"'
        elif kind == "Box":
            shape = f'type="box" size="{_vec(g.halfSide)}"'
        else:
            raise ValueError(f"collision geometry {obj.name} of type {kind} is not supported")
        geoms[obj.parentJoint].append(
            f'<geom name={quoteattr(obj.name)} {shape} {pose} {_LINK} group="3"/>'
        )
    for frame in (*_SOLE_LINKS, *_PALM_FRAMES):
        f = model.frames[model.getFrameId(frame)]
        hx, hy = robot.contact_patches[frame]
        # the box's outer face (frame z = outward normal) is the contact plane
        centre = f.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, -PAD_HALF_THICKNESS]))
        geoms[f.parentJoint].append(
            f'<geom name="{frame}" type="box" size="{hx:.9g} {hy:.9g} {PAD_HALF_THICKNESS}" '
            f'{_pose(centre)} {_PAD} rgba="0.9 0.5 0.1 1"/>'
        )
        geoms[f.parentJoint].append(f'<site name="{frame}" {_pose(f.placement)}/>')

    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(2, model.njoints):
        children[model.parents[j]].append(j)

    def body(j: int, indent: str) -> list[str]:
        name, Y = model.names[j], model.inertias[j]
        link = "pelvis" if j == 1 else name.removesuffix("_joint") + "_link"
        inertia = np.asarray(Y.inertia)
        out = [
            f"{indent}<body name={quoteattr(link)} {_pose(model.jointPlacements[j])}>",
            f'{indent}  <inertial pos="{_vec(Y.lever)}" mass="{Y.mass:.12g}" '
            f'fullinertia="{_vec(inertia[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])}"/>',
        ]
        if j == 1:
            out.append(f'{indent}  <freejoint name="{name}"/>')
        else:
            lo, hi = (
                model.lowerPositionLimit[model.idx_qs[j]],
                model.upperPositionLimit[model.idx_qs[j]],
            )
            axis = _vec(_axis(model.joints[j]))
            out.append(
                f'{indent}  <joint name="{name}" type="hinge" axis="{axis}" '
                f'range="{lo:.9g} {hi:.9g}" limited="true"/>'
            )
        out += [f"{indent}  {g}" for g in geoms[j]]
        for c in children[j]:
            out += body(c, indent + "  ")
        out.append(f"{indent}</body>")
        return out

    actuators = []
    for j, name in enumerate(robot.joint_names):
        effort = float(model.effortLimit[6 + j])
        kp, kv = gains[name]
        # force = kp·ctrl − kp·q − kv·q̇, clamped to the URDF effort (docs/simulation.md)
        actuators.append(
            f'<general name="{name}" joint="{name}" gainprm="{kp:.9g}" '
            f'biastype="affine" biasprm="0 {-kp:.9g} {-kv:.9g}" '
            f'forcelimited="true" forcerange="{-effort:.9g} {effort:.9g}"/>'
        )
    return assets, body(1, "    "), actuators


def _pair(a: str, b: str, mu: float, half: tuple[float, float]) -> str:
    torsion = TORSION * mu * min(half)
    return (
        f'<pair geom1="{a}" geom2="{b}" condim="4" solref="{SOLREF}" '
        f'friction="{mu:.6g} {mu:.6g} {torsion:.6g} 0 0"/>'
    )


def _contact_pairs(scenario: Scenario, robot: RobotModel) -> list[str]:
    """The designed contacts as explicit pairs, μ from the partner interface."""
    mu = {n: scenario.interface(n).friction for n in scenario.passive}
    floor_mu = next((mu[n] for n in mu if scenario.interface(n).body == "floor"), DEFAULT_FRICTION)
    top_mu = next((mu[n] for n in mu if scenario.interface(n).body == "table"), DEFAULT_FRICTION)
    box_half = tuple(0.5 * np.asarray(scenario.box.size))
    pairs = []
    for frame in _SOLE_LINKS:
        pairs.append(_pair(frame, "floor", floor_mu, robot.contact_patches[frame]))
        pairs.append(_pair(frame, "table", DEFAULT_FRICTION, robot.contact_patches[frame]))
        pairs.append(_pair(frame, "box", DEFAULT_FRICTION, robot.contact_patches[frame]))
    for frame in _PALM_FRAMES:
        faces = [mu[n] for n in mu if scenario.interface(n).body == "object"] or [DEFAULT_FRICTION]
        pairs.append(_pair(frame, "box", min(faces), robot.contact_patches[frame]))
        pairs.append(_pair(frame, "table", DEFAULT_FRICTION, robot.contact_patches[frame]))
        pairs.append(_pair(frame, "floor", DEFAULT_FRICTION, robot.contact_patches[frame]))
    pairs.append(_pair("box", "floor", floor_mu, box_half[:2]))
    pairs.append(_pair("box", "table", top_mu, box_half[:2]))
    return pairs


def build_model(
    scenario: Scenario, gains: dict[str, tuple[float, float]] | None = None
) -> SceneModel:
    """The MJCF of ``scenario`` with joint PD gains ``gains`` (name → (kp, kv)), compiled.

    Gains default to ``workers.simulate.controller.default_gains`` of the robot.
    """
    from locoman.workers.simulate.controller import default_gains

    robot = load_robot(scenario.robot.locked_joints)
    gains = gains or default_gains(robot)
    assets, bodies, actuators = _robot_xml(robot, gains)
    centre, half = table_box(scenario)
    box = scenario.box
    bx, by, bz = box.initial_position
    xml = "\n".join(
        [
            f'<mujoco model="locoman {scenario.name}">',
            '  <compiler angle="radian" autolimits="true" boundmass="0" boundinertia="0"/>',
            f'  <option timestep="{TIMESTEP}" integrator="implicitfast" cone="elliptic" '
            'impratio="10" gravity="0 0 -9.81"/>',
            f'  <default><geom friction="{DEFAULT_FRICTION} 0.005 0.0001" '
            f'solref="{SOLREF}"/></default>',
            "  <asset>",
            *[f"    {a}" for a in assets],
            "  </asset>",
            "  <worldbody>",
            f'    <geom name="floor" type="plane" size="0 0 1" {_SCENE}/>',
            f'    <geom name="table" type="box" pos="{_vec(centre)}" size="{_vec(half)}" '
            f'{_SCENE} rgba="0.6 0.45 0.3 1"/>',
            *bodies,
            f'    <body name="box" pos="{bx:.9g} {by:.9g} {bz:.9g}">',
            "      <freejoint/>",
            f'      <inertial pos="0 0 0" mass="{box.mass:.9g}" '
            f'diaginertia="{_vec(box.inertia)}"/>',
            f'      <geom name="box" type="box" size="{_vec(0.5 * np.asarray(box.size))}" '
            f'{_SCENE} rgba="0.8 0.6 0.2 1"/>',
            "    </body>",
            "  </worldbody>",
            "  <contact>",
            *[f"    {p}" for p in _contact_pairs(scenario, robot)],
            "  </contact>",
            "  <actuator>",
            *[f"    {a}" for a in actuators],
            "  </actuator>",
            "</mujoco>",
        ]
    )
    return SceneModel(scenario=scenario, robot=robot, xml=xml)
