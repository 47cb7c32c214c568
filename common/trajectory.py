"""The trajectory file (``.npz``) of problem (10): one immutable ``Trajectory``.

Fields, shapes and frames follow the trajectory-file contract (docs/trajectory.md) exactly;
``docs/trajectory.md`` documents them and the discretisation they obey. N is the
number of intervals (N+1 knots), K the number of stages (K+1 modes c_0..c_K, c_K
holding at the last knot). Interval i runs from ``t[i]`` to ``t[i+1]`` and belongs
to stage ``mode_index[i]``. Units: [m], [rad], [s], [kg], [N], [N·m].

The file holds plain arrays only (strings as fixed-width unicode arrays), written
with ``np.savez`` and read with ``allow_pickle=False``; the wire carries the same
dict of arrays (``to_arrays`` / ``from_arrays``).
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np

from locoman.common.errors import TrajectoryError

#: The float arrays of the contract (every value must be finite).
FLOAT_FIELDS = (
    "t", "q", "v", "h", "object_pose", "object_twist", "wrenches", "contact_points", "durations",
    "hold_wrenches", "hold_points",
)  # fmt: skip
#: The ``.npz`` keys, in contract order.
FIELDS = (
    "t",
    "q",
    "v",
    "h",
    "object_pose",
    "object_twist",
    "wrenches",
    "contact_points",
    "interfaces",
    "mode_index",
    "modes",
    "durations",
    "scenario",
    "joint_names",
    "hold_wrenches",
    "hold_points",
)
_TEXT = ("interfaces", "modes", "scenario", "joint_names")
#: Fields a file may lack: files written before ``joint_names`` existed load with ``()``,
#: before the hold of c_K with empty arrays (the validator then fails ``hold``).
OPTIONAL = ("joint_names", "hold_wrenches", "hold_points")
#: Configuration columns before the first joint (base position, quaternion x y z w).
BASE_NQ = 7


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A solution of problem (10) in the trajectory-file layout (arrays are read-only).

    Attributes:
        t: knot times [s], (N+1,), strictly increasing.
        q: robot configurations (N+1, nq), pinocchio order, base quaternion x y z w.
        v: robot velocities (N+1, nv), base (v, ω) in the base frame, then joint rates.
        h: centroidal momentum (N+1, 6): linear [kg·m/s], then angular about the CoM.
        object_pose: box centre [m] and quaternion x y z w (N+1, 7).
        object_twist: box body twist (N+1, 6): linear [m/s], angular [rad/s].
        wrenches: (N, n_interfaces, 6) force [N] then moment [N·m] about the contact
            point, world axes, exerted ON the interface's own body (robot link or box).
        contact_points: (N, n_interfaces, 3) world contact points [m].
        interfaces: active interface names, scenario order (n_interfaces,).
        mode_index: (N,) stage of each interval, non-decreasing 0..K-1, no stage empty.
        modes: text forms of c_0..c_K (K+1,).
        durations: stage durations T_k [s] (K,).
        scenario: the scenario's TOML text.
        joint_names: the robot's joints in pinocchio order: ``q[:, 7 + j]`` and
            ``v[:, 6 + j]`` belong to ``joint_names[j]``. ``()`` = not recorded (a file
            written before the field existed; readers derive it from the scenario's model).
        hold_wrenches: (n_interfaces, 6) the *hold* of c_K at the last knot: the wrenches
            (same convention as ``wrenches``) with which the goal mode's contacts keep the
            robot at rest there (and a placed box); (0, 6) = not recorded.
        hold_points: (n_interfaces, 3) their world contact points [m]; (0, 3) likewise.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    h: np.ndarray
    object_pose: np.ndarray
    object_twist: np.ndarray
    wrenches: np.ndarray
    contact_points: np.ndarray
    interfaces: tuple[str, ...]
    mode_index: np.ndarray
    modes: tuple[str, ...]
    durations: np.ndarray
    scenario: str
    joint_names: tuple[str, ...] = ()
    hold_wrenches: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    hold_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        for name in FIELDS:
            if name in _TEXT:
                continue
            value = getattr(self, name)
            kind = "i" if name == "mode_index" else "f"
            try:
                arr = np.array(value, dtype=np.int64 if kind == "i" else np.float64)
            except (TypeError, ValueError) as exc:
                raise TrajectoryError(f"trajectory field {name!r}: not numeric ({exc})") from None
            if kind == "i" and not np.array_equal(arr, np.asarray(value)):
                raise TrajectoryError("trajectory field 'mode_index': must hold integers")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "interfaces", _texts("interfaces", self.interfaces))
        object.__setattr__(self, "modes", _texts("modes", self.modes))
        object.__setattr__(self, "joint_names", _texts("joint_names", self.joint_names))
        if not isinstance(self.scenario, str):
            raise TrajectoryError("trajectory field 'scenario': must be the TOML text (a string)")
        self._check_shapes()

    def _check_shapes(self) -> None:
        n1 = self.t.shape[0] if self.t.ndim == 1 else -1
        if n1 < 2:
            raise TrajectoryError(
                f"trajectory field 't': expected shape (N+1,), N ≥ 1, got {self.t.shape}"
            )
        n, ni, k = n1 - 1, len(self.interfaces), len(self.durations)
        nq = self.q.shape[1] if self.q.ndim == 2 else -1
        expected = {
            "q": (n1, nq if nq >= 7 else "nq ≥ 7"),
            "v": (n1, nq - 1),
            "h": (n1, 6),
            "object_pose": (n1, 7),
            "object_twist": (n1, 6),
            "wrenches": (n, ni, 6),
            "contact_points": (n, ni, 3),
            "mode_index": (n,),
            "durations": (k,),
            "hold_wrenches": (ni, 6),
            "hold_points": (ni, 3),
        }
        for name, shape in expected.items():
            got = getattr(self, name).shape
            if name.startswith("hold_") and got == (0, shape[1]):
                continue  # not recorded (a file written before the hold)
            if got != shape:
                got = getattr(self, name).shape
                raise TrajectoryError(
                    f"trajectory field {name!r}: expected shape {shape}, got {got}"
                )
        if self.durations.ndim != 1 or k < 1:
            raise TrajectoryError("trajectory field 'durations': expected (K,) with K ≥ 1")
        if len(self.modes) != k + 1:
            raise TrajectoryError(
                f"trajectory field 'modes': expected K+1 = {k + 1} modes, got {len(self.modes)}"
            )
        nj = len(self.joint_names)
        if nj and (nj != nq - BASE_NQ or len(set(self.joint_names)) != nj):
            raise TrajectoryError(
                f"trajectory field 'joint_names': expected {nq - BASE_NQ} distinct names "
                f"(nq − 7), got {nj}"
            )
        if ni < 1 or len(set(self.interfaces)) != ni:
            raise TrajectoryError("trajectory field 'interfaces': expected distinct names")
        if not np.all(np.diff(self.t) > 0):
            raise TrajectoryError("trajectory field 't': knot times must increase strictly")
        stages = np.unique(self.mode_index)
        if np.any(np.diff(self.mode_index) < 0) or not np.array_equal(stages, np.arange(k)):
            raise TrajectoryError(
                f"trajectory field 'mode_index': expected non-decreasing stages covering 0..{k - 1}"
            )

    # ------------------------------------------------------------------ views
    @property
    def n_intervals(self) -> int:
        """N: the number of intervals (knots are 0..N)."""
        return len(self.t) - 1

    @property
    def n_stages(self) -> int:
        """K: the number of stages c_0..c_{K-1}."""
        return len(self.durations)

    @property
    def dt(self) -> np.ndarray:
        """Interval lengths dt_i = t[i+1] − t[i] [s], (N,)."""
        return np.diff(self.t)

    def stage_of(self, i: int) -> int:
        """Stage k(i) of interval i (eq. 10); the last knot i = N belongs to c_K (returns K)."""
        if not 0 <= i <= self.n_intervals:
            raise IndexError(f"interval {i} out of range 0..{self.n_intervals}")
        return self.n_stages if i == self.n_intervals else int(self.mode_index[i])

    def stage_knots(self, k: int) -> range:
        """Knots of stage k: from its first interval's start to its last interval's end."""
        idx = np.flatnonzero(self.mode_index == k)
        return range(int(idx[0]), int(idx[-1]) + 2)

    def interface_index(self, name: str) -> int:
        """Column of ``name`` in ``wrenches`` / ``contact_points``."""
        try:
            return self.interfaces.index(name)
        except ValueError:
            raise TrajectoryError(f"no interface {name!r} in this trajectory") from None

    @cached_property
    def _scenario_obj(self):
        from locoman.common.scenario_files import parse_scenario

        return parse_scenario(self.scenario, source="<trajectory scenario>")

    def scenario_obj(self):
        """The embedded scenario, parsed (``ScenarioError`` if the TOML is bad)."""
        return self._scenario_obj

    # ------------------------------------------------------------------ wire / file
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays keyed by the contract's field names (strings as unicode arrays)."""
        out = {}
        for name in FIELDS:
            value = getattr(self, name)
            if name in ("interfaces", "modes", "joint_names"):
                out[name] = np.array(value, dtype=np.str_)
            elif name == "scenario":
                out[name] = np.array(value, dtype=np.str_)
            else:
                out[name] = np.array(value)
        return out

    @classmethod
    def from_arrays(cls, arrays) -> Trajectory:
        """Inverse of ``to_arrays``; raises ``TrajectoryError`` naming a missing/bad field."""
        missing = [k for k in FIELDS if k not in arrays and k not in OPTIONAL]
        if missing:
            raise TrajectoryError("trajectory is missing field(s): " + ", ".join(missing))
        values = {}
        for name in FIELDS:
            if name not in arrays:
                continue
            a = np.asarray(arrays[name])
            if name in _TEXT:
                if a.dtype.kind != "U" and not (name in OPTIONAL and a.size == 0):
                    raise TrajectoryError(
                        f"trajectory field {name!r}: expected text, got {a.dtype}"
                    )
                if name == "scenario":
                    if a.ndim > 1 or a.size != 1:  # 0-d; (1,) after np.ascontiguousarray
                        raise TrajectoryError("trajectory field 'scenario': expected one string")
                    values[name] = str(a.reshape(())[()])
                else:
                    if a.ndim != 1:
                        raise TrajectoryError(f"trajectory field {name!r}: expected a 1-D list")
                    values[name] = tuple(str(s) for s in a)
            else:
                if a.dtype.kind not in "iuf":
                    raise TrajectoryError(
                        f"trajectory field {name!r}: expected numbers, got {a.dtype}"
                    )
                values[name] = a
        return cls(**values)

    def save(self, path: str | os.PathLike) -> None:
        """Write the ``.npz`` file (``np.savez``; no pickled objects)."""
        with open(path, "wb") as fh:
            np.savez(fh, **self.to_arrays())

    @classmethod
    def load(cls, path: str | os.PathLike) -> Trajectory:
        """Read a ``.npz`` file; ``TrajectoryError`` if missing, corrupt or off-contract."""
        try:
            with np.load(path, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except FileNotFoundError:
            raise TrajectoryError(f"{path}: no such trajectory file") from None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
            raise TrajectoryError(f"{path}: not a readable .npz trajectory ({exc})") from None
        try:
            return cls.from_arrays(arrays)
        except TrajectoryError as exc:
            raise TrajectoryError(f"{path}: {exc}") from None

    def replace(self, **changes) -> Trajectory:
        """A copy with some fields replaced (arrays are copied, so tampering is safe)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return Trajectory(**values)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Trajectory):
            return NotImplemented
        a, b = self.to_arrays(), other.to_arrays()
        return all(a[k].shape == b[k].shape and np.array_equal(a[k], b[k]) for k in FIELDS)

    __hash__ = None  # type: ignore[assignment]


def load(path: str | os.PathLike) -> Trajectory:
    """``Trajectory.load``: read a trajectory file (``TrajectoryError`` if unreadable)."""
    return Trajectory.load(path)


def _texts(name: str, value) -> tuple[str, ...]:
    if isinstance(value, str):
        raise TrajectoryError(f"trajectory field {name!r}: expected a list of strings")
    try:
        items = tuple(value)
    except TypeError:
        raise TrajectoryError(f"trajectory field {name!r}: expected a list of strings") from None
    if not all(isinstance(s, str | np.str_) for s in items):
        raise TrajectoryError(f"trajectory field {name!r}: expected a list of strings")
    return tuple(str(s) for s in items)
