"""The paper's two scenes under the paper's search rules, for tests written for them.

The shipped files use the discovery preset; a test of the paper's rules (full
expansion, the seeded random order, all of Γ at the depth limit) takes these copies,
whose ``[search]`` table spells the three rules out (so a test may edit one line).
"""

from __future__ import annotations

import os
import tempfile
from functools import cache
from pathlib import Path

from locoman.common.scenario import Scenario
from locoman.common.scenario_files import parse_scenario, resolve
from locoman.common.search_rules import with_search

PAPER_RULES = {
    "rules": "paper",
    "expansion": "full",
    "order": "random",
    "goal_only_at_limit": False,
}


@cache
def paper_text(name: str) -> str:
    """The shipped scene ``name`` with ``rules = "paper"`` and the three rule lines."""
    path = resolve(name)
    return with_search(path.read_text(encoding="utf-8"), str(path), **PAPER_RULES)


@cache
def paper_file(name: str) -> Path:
    """``paper_text(name)`` as a file (named like the scene) in a folder of this process."""
    folder = Path(tempfile.gettempdir()) / f"locoman-paper-{os.getpid()}"
    folder.mkdir(exist_ok=True)
    out = folder / f"{name}.toml"
    out.write_text(paper_text(name), encoding="utf-8")
    return out


def paper_scenario(name: str) -> Scenario:
    """``paper_text(name)`` parsed."""
    return parse_scenario(paper_text(name), source=str(paper_file(name)))
