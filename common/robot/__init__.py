"""G1 robot model: pinocchio loading, CasADi symbolic model, object body, collision
primitives and an on-disk cache of compiled CasADi functions."""

from common.robot.body import RigidBox
from common.robot.cache import compiled
from common.robot.collision import (
    PAIR_KINDS,
    SPHERES,
    CollisionModel,
    Pair,
    Sphere,
    coal_distances,
    collision_pairs,
)
from common.robot.loading import RobotModel, load_robot
from common.robot.symbolic import SymbolicModel

__all__ = [
    "PAIR_KINDS",
    "SPHERES",
    "CollisionModel",
    "Pair",
    "RigidBox",
    "RobotModel",
    "Sphere",
    "SymbolicModel",
    "coal_distances",
    "collision_pairs",
    "compiled",
    "load_robot",
]
