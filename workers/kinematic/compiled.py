"""Compiled problem (8) solvers cached on disk, one per (scenario structure, depth).

A cached solver is loaded without building any CasADi expression: the entry is
keyed by the NLP's structure, the source of the modules that define it, the CasADi
version and the compiler flags; it holds the IPOPT problem's code-generated
functions as a shared object (``nlpsol(..., "ipopt", "x.so")``), the ``configs``
function (CasADi serialisation) and the block layout (JSON). IPOPT's options are
given when the entry is loaded, so one depth-1 entry serves the joint depth-1 solve
and the incremental one (``INCREMENTAL_OPTIONS``). Writes are atomic (a ``.build-*``
folder naming its owner, then ``os.replace``).

``LOCOMAN_KIN_COMPILE`` selects what is compiled: ``0`` nothing (the SX solvers,
interpreted; no C compiler needed), ``1`` (the default) the depth-1 NLP (every depth-1
prefix and every incremental solve: 3× faster solves, after ~3 min of
gcc once per scenario structure), ``N`` every depth up to N, ``all`` every depth (gcc
needs 18 / 34 min and 8.6 / 13.1 GiB for the depth-2 / depth-3 NLP, measured).
``background.py`` has a missing entry compiled by a detached process
(``compile_entry.py``), so no job waits for gcc; ``locoman compile`` compiles in the
foreground.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
from pathlib import Path

import casadi as ca
import numpy as np

from locoman.common import robot as robot_package
from locoman.common.robot import Pair
from locoman.common.robot.builds import build_dir
from locoman.common.robot.cache import CFLAGS, default_cache_dir
from locoman.common.robot.compiler import run_compiler
from locoman.common.scenario import Scenario
from locoman.workers.kinematic import nlp as nlp_module
from locoman.workers.kinematic import surfaces
from locoman.workers.kinematic.nlp import Block, KinematicNLP, ipopt_options, structure_key

log = logging.getLogger(__name__)
_SOURCES = (
    nlp_module.__file__,
    surfaces.__file__,
    *Path(robot_package.__file__).parent.glob("*.py"),
)


def entry_key(scenario: Scenario, depth: int) -> str:
    """Digest of everything the compiled functions depend on (not IPOPT's options)."""
    h = hashlib.sha256(repr(structure_key(scenario, depth)).encode())
    for path in sorted(str(p) for p in _SOURCES):
        h.update(Path(path).read_bytes())
    h.update(ca.__version__.encode())
    h.update(" ".join(CFLAGS).encode())
    return h.hexdigest()[:20]


def entry_folder(scenario: Scenario, depth: int) -> Path:
    """The cache entry's directory (it holds ``meta.json`` once complete)."""
    return default_cache_dir() / "kinematic" / f"kin{depth}_{entry_key(scenario, depth)}"


def compiled_depths() -> int:
    """The largest depth compiled under ``LOCOMAN_KIN_COMPILE`` (0: none)."""
    value = os.environ.get("LOCOMAN_KIN_COMPILE", "1").strip().lower()
    if value == "all":
        return 1 << 30
    if value == "" or value.isdigit():
        return int(value or 0)
    raise ValueError(f"LOCOMAN_KIN_COMPILE={value!r}; valid: 0, 1, 2, ... (up to that depth), all")


def _options(scenario: Scenario, options: dict | None) -> dict:
    return {**ipopt_options(scenario), **(options or {})}


def load(folder: Path, scenario: Scenario, depth: int, options=None) -> KinematicNLP:
    meta = json.loads((folder / "meta.json").read_text())
    opts = _options(scenario, options)
    solver = ca.nlpsol(f"kin{depth}", "ipopt", str(folder / "nlp.so"), opts)
    configs = ca.Function.load(str(folder / "configs.casadi"))
    blocks = [Block(**b) for b in meta["blocks"]]
    pairs = tuple(Pair(*p) for p in meta["pairs"])
    return KinematicNLP(
        depth=depth,
        nq=meta["nq"],
        nv=meta["nv"],
        nx=meta["nx"],
        np_=meta["np"],
        ng=meta["ng"],
        solver=solver,
        configs=configs,
        blocks=blocks,
        pairs=pairs,
        groups=np.array(meta["groups"], dtype=int),
        lbx=np.array(meta["lbx"], dtype=float),
        joint_slices=[tuple(s) for s in meta["joint_slices"]],
    )


def stage(nlp: KinematicNLP, folder: Path) -> Path:
    """Write the solver's C code, ``configs`` and layout into a fresh temporary directory
    beside ``folder`` (CasADi work: call from the thread that owns ``nlp``)."""
    tmp = build_dir(folder.parent)
    try:
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            nlp.solver.generate_dependencies("nlp.c")
        finally:
            os.chdir(cwd)
        nlp.configs.save(str(tmp / "configs.casadi"))
        meta = {
            "nq": nlp.nq,
            "nv": nlp.nv,
            "nx": nlp.nx,
            "np": nlp.np_,
            "ng": nlp.ng,
            "blocks": [vars(b) for b in nlp.blocks],
            "pairs": [[p.kind, p.a, p.b] for p in nlp.pairs],
            "groups": nlp.groups.tolist(),
            "lbx": nlp.lbx.tolist(),
            "joint_slices": [list(s) for s in nlp.joint_slices],
        }
        (tmp / "meta.json").write_text(json.dumps(meta, default=float))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp


def finish(tmp: Path, folder: Path, cc: str, timeout_s: float | None = None) -> None:
    """Compile the staged C code (``nlp.c``) and move the entry into place (no CasADi:
    any thread); ``OSError`` if the compiler fails or runs over ``timeout_s`` [s]."""
    try:
        cmd = [cc, *CFLAGS, str(tmp / "nlp.c"), "-o", str(tmp / "nlp.so"), "-lm"]
        proc = run_compiler(cmd, timeout_s=timeout_s)
        if proc.returncode != 0:
            raise OSError(f"{cc} exited {proc.returncode}: {proc.stderr[-500:]}")
        (tmp / "nlp.c").unlink()
        (tmp / "owner").unlink(missing_ok=True)
        tmp.chmod(0o755)  # mkdtemp's 0700 would hide the entry from other users
        os.replace(tmp, folder)  # atomic; fails if another process stored it first
    except OSError:
        if not (folder / "meta.json").exists():
            raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
