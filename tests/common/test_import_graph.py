"""The import graph of ``common/``: no cycles, and nothing above it imported; and the
workers never touch the database (no SQLite, SQLAlchemy or coordinator store import)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _module(path: Path) -> str:
    parts = ("locoman", *path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every module named by an import anywhere in the file (function-local ones too)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def _graph() -> dict[str, set[str]]:
    files = {_module(p): p for p in (ROOT / "common").rglob("*.py")}
    return {m: {n for n in _imports(p) if n in files and n != m} for m, p in files.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return stack[stack.index(n) :] + [n]
            if n not in state and (found := visit(n)) is not None:
                return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)) is not None:
            return found
    return None


def test_common_has_no_import_cycle():
    """No module of common/ reaches itself through imports, local imports included."""
    cycle = _cycle(_graph())
    assert cycle is None, " -> ".join(cycle)


def test_the_cycle_finder_finds_a_cycle():
    """The walker reports a planted cycle (so a pass above means something)."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_common_imports_nothing_above_it():
    """common/ never imports coordinator, workers or viewer (imports point down)."""
    for path in (ROOT / "common").rglob("*.py"):
        above = {
            n
            for n in _imports(path)
            if n.split(".")[:2]
            in (["locoman", "coordinator"], ["locoman", "workers"], ["locoman", "viewer"])
        }
        assert not above, f"{path.relative_to(ROOT)} imports {sorted(above)}"


DATABASE_MODULES = ("sqlite3", "sqlalchemy", "locoman.coordinator")


def _database_imports(path: Path) -> set[str]:
    """The imports of ``path`` that reach a database: SQLite, SQLAlchemy, the coordinator."""
    return {
        n for n in _imports(path) if any(n == m or n.startswith(f"{m}.") for m in DATABASE_MODULES)
    }


def test_workers_never_touch_the_database():
    """No module of workers/ imports sqlite3, sqlalchemy or the coordinator (its store):
    a worker's inputs are messages and files (the replay solver's trace file)."""
    found = {
        str(p.relative_to(ROOT)): sorted(_database_imports(p))
        for p in sorted((ROOT / "workers").rglob("*.py"))
        if _database_imports(p)
    }
    assert found == {}


def test_the_database_import_check_finds_one(tmp_path):
    """The check above reports planted imports, function-local ones too."""
    planted = tmp_path / "m.py"
    planted.write_text(
        "import os\nimport sqlite3\ndef f():\n    from sqlalchemy import select\n"
        "    from locoman.coordinator.store import codec\n"
    )
    assert _database_imports(planted) >= {
        "sqlite3",
        "sqlalchemy",
        "locoman.coordinator.store",
    }
