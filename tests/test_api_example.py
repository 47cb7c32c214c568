"""docs/python.md, the API's worked example: its code blocks run in order and work."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.M | re.S)


def blocks() -> list[str]:
    """The ``python`` code blocks of docs/python.md, in order."""
    return BLOCK.findall((ROOT / "docs" / "python.md").read_text())


def test_the_example_has_its_blocks():
    """The page has the four blocks (scene, sequence, search, database) the test runs."""
    found = blocks()
    assert len(found) == 4 and "locoman.search(" in found[2] and "open_database" in found[3]


@pytest.mark.slow
def test_the_documented_session_runs(tmp_path, monkeypatch):
    """Every block of docs/python.md runs in one namespace in an empty folder: the
    sequence validates, the search writes its database and the page plays its best."""
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for k, code in enumerate(blocks()):
        exec(compile(code, f"docs/python.md block {k + 1}", "exec"), namespace)
    assert namespace["summary"]["status"] == "done"
    assert namespace["solutions"] and (tmp_path / "best.html").stat().st_size > 100_000
