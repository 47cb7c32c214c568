"""G1 robot model: pinocchio loading, CasADi symbolic model, object body, collision
primitives and an on-disk cache of compiled CasADi functions.

Names load lazily (PEP 562): ``from common.robot import load_robot, coal_distances``
imports pinocchio and coal but not CasADi, so numeric checkers stay CasADi-free.
"""

from __future__ import annotations

import importlib

_WHERE = {
    "RigidBox": "body",
    "compiled": "cache",
    "CollisionModel": "collision",
    "PAIR_KINDS": "primitives",
    "SPHERES": "primitives",
    "Pair": "primitives",
    "Sphere": "primitives",
    "coal_distances": "primitives",
    "collision_pairs": "primitives",
    "RobotModel": "loading",
    "load_robot": "loading",
    "SymbolicModel": "symbolic",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"locoman.common.robot.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'locoman.common.robot' has no attribute {name!r}")
