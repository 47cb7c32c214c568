"""One compile of a kinematic cache entry, run by whoever holds the entry's lock.

An entry ``kin<depth>_<key>/`` has a lock file beside it (``….lock``) that the
compiling process holds with an exclusive ``flock``; the kernel drops it when that
process exits, however it exits, so at most one compile per entry runs on a host and a
dead holder never blocks anyone. A process that needs a missing entry (``request``)
takes the lock without waiting and, if it got it, starts this module's ``main`` as a
detached process (``python -c``, a session of its own)
that inherits the locked file descriptor: the lock passes to the child with no moment
in which it is free. The child builds the NLP, writes its C code, takes a compiler
slot (``common/robot/slots.py``), runs gcc under the supervisor that kills gcc and
``cc1`` with it (``common/robot/compiler.py``) and moves the entry into place; its
caller may exit at any time. A compile that fails leaves ``….failed`` (the reason)
and no further background attempt (``locoman compile`` retries); ``….log`` holds the
child's log. ``locoman compile`` runs ``compile_locked`` in the foreground instead.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from locoman.common.hostpid import owner_line
from locoman.common.robot.builds import build_dir, clean_stale_builds
from locoman.common.robot.cache import default_cache_dir
from locoman.common.scenario import Scenario
from locoman.common.scenario_files import parse_scenario

log = logging.getLogger(__name__)

#: A compile running longer than this [s] is killed and counts as failed (gcc needs ~3
#: min for the depth-1 NLP, 18 min for depth 2 and 34 min for depth 3 on a shared core).
COMPILE_TIMEOUT_S = 3 * 3600.0


@dataclass(frozen=True)
class EntrySpec:
    """A cache entry to compile: the depth-``depth`` NLP of ``scenario``'s structure, or
    (``kind="probe"``) a two-variable IPOPT problem of the same form that gcc compiles
    in a fraction of a second (the cache, lock and slot machinery in tests)."""

    folder: Path
    depth: int
    scenario: Scenario | None = None
    kind: str = "kin"

    @property
    def lock(self) -> Path:
        return self.folder.with_name(self.folder.name + ".lock")

    @property
    def failed(self) -> Path:
        return self.folder.with_name(self.folder.name + ".failed")

    @property
    def log(self) -> Path:
        return self.folder.with_name(self.folder.name + ".log")

    def done(self) -> bool:
        """Whether the entry is complete on disk."""
        return (self.folder / "meta.json").exists()

    def to_json(self) -> bytes:
        """The spec as JSON for the detached process (the scenario by its file text)."""
        scenario = None
        if self.scenario is not None:
            scenario = {"text": self.scenario.text, "source": self.scenario.source}
        body = {"folder": str(self.folder), "depth": self.depth, "kind": self.kind}
        return json.dumps(body | {"scenario": scenario}).encode()

    @classmethod
    def from_json(cls, data: bytes) -> EntrySpec:
        """The spec ``to_json`` wrote (the scenario parsed again from its text)."""
        body = json.loads(data)
        scenario = body["scenario"]
        if scenario is not None:
            scenario = parse_scenario(scenario["text"], source=scenario["source"])
        return cls(Path(body["folder"]), int(body["depth"]), scenario, str(body["kind"]))


def kin_spec(scenario: Scenario, depth: int) -> EntrySpec:
    """The entry of the depth-``depth`` kinematic NLP of ``scenario``'s structure."""
    from locoman.workers.kinematic.compiled import entry_folder

    return EntrySpec(entry_folder(scenario, depth), depth, scenario)


def probe_spec(name: str = "probe") -> EntrySpec:
    """A probe entry ``<cache>/kinematic/probe_<name>`` (see ``EntrySpec``)."""
    return EntrySpec(default_cache_dir() / "kinematic" / f"probe_{name}", 1, None, "probe")


def try_lock(spec: EntrySpec):
    """The entry's lock file, locked, or None while another process holds it."""
    spec.lock.parent.mkdir(parents=True, exist_ok=True)
    fh = open(spec.lock, "a+")  # noqa: SIM115 (returned open: it holds the lock)
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        return None
    return fh


def is_compiling(spec: EntrySpec) -> bool:
    """Whether some process holds the entry's lock now."""
    fh = try_lock(spec)
    if fh is None:
        return True
    fh.close()
    return False


def holder(spec: EntrySpec) -> str:
    """What the lock file says about its (last) holder: ``<pid> <host>``."""
    try:
        return spec.lock.read_text().strip()
    except OSError:
        return ""


def mark_held(fh) -> None:
    fh.seek(0)
    fh.truncate()
    fh.write(owner_line())
    fh.flush()


def _stage_probe(folder: Path) -> Path:
    import casadi as ca

    x = ca.SX.sym("x", 2)
    solver = ca.nlpsol("probe", "ipopt", {"x": x, "f": ca.sumsqr(x - 1)})
    tmp = build_dir(folder.parent)
    cwd = os.getcwd()
    try:
        os.chdir(tmp)
        solver.generate_dependencies("nlp.c")
    finally:
        os.chdir(cwd)
    (tmp / "meta.json").write_text(json.dumps({"probe": True}))
    return tmp


def compile_locked(spec: EntrySpec) -> None:
    """Build, stage, compile and install ``spec``'s entry; the caller holds the lock.
    ``OSError`` (also written to ``spec.failed``) if there is no compiler or it fails."""
    from locoman.workers.kinematic.compiled import finish, stage

    clean_stale_builds(spec.folder.parent)
    if spec.done():
        return
    try:
        cc = shutil.which(os.environ.get("CC", "gcc"))
        if cc is None:
            raise OSError("no C compiler ($CC or gcc)")
        if spec.kind == "probe":
            tmp = _stage_probe(spec.folder)
        else:
            from locoman.workers.kinematic.nlp import build_nlp

            tmp = stage(build_nlp(spec.scenario, spec.depth), spec.folder)
        finish(tmp, spec.folder, cc, timeout_s=COMPILE_TIMEOUT_S)
    except OSError as exc:
        spec.failed.write_text(f"{exc}\n")
        raise
    spec.failed.unlink(missing_ok=True)


def request(spec: EntrySpec) -> subprocess.Popen | None:
    """Start the detached compile of ``spec`` unless the entry exists, its last compile
    failed, or another process compiles it; the started process, else None."""
    if spec.done() or spec.failed.exists():
        return None
    fh = try_lock(spec)
    if fh is None:
        return None
    try:
        if spec.done():  # installed between the first look and the lock
            return None
        with open(spec.log, "w") as err:
            proc = subprocess.Popen(
                [sys.executable, "-c", _MAIN, "--lock-fd", str(fh.fileno())],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=err,
                pass_fds=(fh.fileno(),),
                cwd=spec.folder.parent,
                start_new_session=True,  # outlives its caller, untouched by its Ctrl-C
            )
        with contextlib.suppress(BrokenPipeError):
            proc.stdin.write(spec.to_json())
            proc.stdin.close()
        log.info("compiling %s in process %d", spec.folder.name, proc.pid)
        return proc
    finally:
        fh.close()  # the child's copy of the descriptor keeps the lock


#: The detached process's program (``-c``: ``-m`` would import this module twice, once
#: through the package and once as ``__main__``).
_MAIN = f"import sys; from {__name__} import main; sys.exit(main())"


def _stop(signum, _frame):
    raise SystemExit(128 + signum)  # unwinds: the build folder goes, gcc is killed


def main(argv: list[str] | None = None) -> int:
    """The detached compile: the spec on stdin (JSON), the locked descriptor given."""
    parser = argparse.ArgumentParser(prog="compile_entry")
    parser.add_argument("--lock-fd", type=int, required=True)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    signal.signal(signal.SIGTERM, _stop)
    spec = EntrySpec.from_json(sys.stdin.buffer.read())
    os.set_inheritable(args.lock_fd, False)  # gcc and the supervisor get no copy
    lock = os.fdopen(args.lock_fd, "a+")
    mark_held(lock)
    try:
        compile_locked(spec)
    except OSError as exc:
        log.warning("compiling %s failed: %s", spec.folder.name, exc)
        return 1
    finally:
        lock.close()
    log.info("compiled %s", spec.folder.name)
    return 0
