"""The coordinator's layering, read from its source with ``ast``: no import cycle among
its modules, and SQL only in the storage layer (``coordinator/store/``)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from locoman.coordinator.owners.audit import AuditRecorder
from locoman.coordinator.owners.owner import JobOwner
from locoman.coordinator.owners.run import RunRecorder
from tests.common.test_import_graph import _cycle

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "coordinator"
SQL_CALL = re.compile(r"execute\(|select\(|insert\(|update\(")


def _name(path: Path) -> str:
    parts = ("locoman", *path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The coordinator modules ``name`` imports, at any depth of its body (inside
    functions and ``if TYPE_CHECKING`` too): ``from a.b import c`` is ``a.b.c`` when that
    is a module, else ``a.b``."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                out.add(sub if sub in known else node.module)
    return {m for m in out if m in known and m != name}


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    known = set(modules)
    return {name: _imports(name, path, known) for name, path in modules.items()}


def _without_own_submodules(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """``graph`` less the edges from a package's ``__init__`` to its own submodules: Python
    runs the package first either way, so such an edge closes no cycle."""
    return {name: {m for m in deps if not m.startswith(f"{name}.")} for name, deps in graph.items()}


def test_no_import_cycle_among_coordinator_modules():
    """No coordinator module imports, directly or not, a module that imports it back."""
    cycle = _cycle(_without_own_submodules(_graph()))
    assert cycle is None, " -> ".join(cycle)


def test_a_package_importing_its_own_submodule_is_no_cycle():
    """``p`` importing ``p.x`` and ``p.x`` importing ``p`` is no cycle; ``p.x`` and ``q``
    importing each other is one (``_cycle`` itself: tests/common/test_import_graph.py)."""
    assert _cycle(_without_own_submodules({"p": {"p.x"}, "p.x": {"p"}})) is None
    assert _cycle(_without_own_submodules({"p.x": {"q"}, "q": {"p.x"}})) == ["p.x", "q", "p.x"]


def test_sql_only_in_the_store():
    """``execute(``, ``select(``, ``insert(``, ``update(`` appear in no coordinator file
    outside ``coordinator/store/``."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.is_relative_to(PACKAGE / "store"):
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if SQL_CALL.search(line):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert found == []


def test_search_is_pure():
    """The tree's logic (``coordinator.search``) imports neither the store, the queue,
    the owners nor SQLAlchemy."""
    graph = _graph()
    for name, path in _modules().items():
        if not name.startswith("locoman.coordinator.search"):
            continue
        tree = ast.parse(path.read_text())
        roots = {
            a.name.split(".")[0]
            for n in ast.walk(tree)
            if isinstance(n, ast.Import)
            for a in n.names
        } | {
            n.module.split(".")[0]
            for n in ast.walk(tree)
            if isinstance(n, ast.ImportFrom) and n.module
        }
        assert "sqlalchemy" not in roots, name
        assert not {m for m in graph[name] if not m.startswith("locoman.coordinator.search")}, name


def test_both_owners_are_job_owners():
    """``RunRecorder`` and ``AuditRecorder`` define every method and property of
    ``JobOwner`` (its attributes are set per instance: see the next test)."""
    methods = {name for name in vars(JobOwner) if not name.startswith("_")}
    assert {"close", "choose", "finished", "kin_done", "to_done", "sim_done"} <= methods
    for cls in (RunRecorder, AuditRecorder):
        assert methods <= set(dir(cls)), (cls.__name__, methods - set(dir(cls)))


def test_loaded_owners_satisfy_the_protocol(engine):
    """A loaded run and a loaded audit are ``JobOwner`` instances (``runtime_checkable``)."""
    from locoman.coordinator.owners import audit
    from tests.coordinator.conftest import drive, new_run

    run = new_run(engine, iterations=30)
    assert isinstance(run, JobOwner)
    drive(engine, run)
    from locoman.coordinator import store

    with engine.begin() as conn:
        store.update_run(conn, run.run_id, status="done")
        audit_id = audit.start(conn, run.run_id, 2, seed=0)
        assert isinstance(audit.AuditRecorder.load(conn, audit_id), JobOwner)
