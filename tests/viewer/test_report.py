"""``locoman report`` and ``locoman show RUN --best N`` on a finished instant-solver run."""

from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from typer.testing import CliRunner

from locoman.coordinator import reports, store
from locoman.coordinator.cli import app
from locoman.coordinator.queue.runner import run_embedded
from tests.viewer.browser import open_page


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("href", "src") and value:
                self.links.append(value)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """(db, run id, solution rows) of a 40-iteration instant-solver run."""
    db = tmp_path_factory.mktemp("report") / "r.db"
    summary = run_embedded(
        "scenario1", iterations=40, seed=2, workers=1, db=db, solver="instant", timeout_s=120
    )
    engine = store.make_engine(db, readonly=True)
    with engine.connect() as conn:
        sols = reports.list_solutions(conn, summary["run_id"])
    engine.dispose()
    assert sum(s["validated"] for s in sols) >= 2, sols
    return db, summary["run_id"], sols


@pytest.fixture(scope="module")
def report_dir(finished, tmp_path_factory):
    db, run_id, _ = finished
    out = tmp_path_factory.mktemp("out") / "rep"
    args = ["report", str(run_id), "--db", str(db), "--out", str(out), "--best", "3"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return out


def test_every_link_resolves_to_a_written_file(report_dir, finished):
    """Every href/src of index.html names a file the report wrote; each played id is in the page."""
    parser = _Links()
    parser.feed((report_dir / "index.html").read_text(encoding="utf-8"))
    assert parser.links, "the report links nothing"
    played = (report_dir / "playback.html").read_text(encoding="utf-8")
    for link in parser.links:
        parts = urlsplit(link)
        assert not parts.scheme and not parts.netloc, link  # relative, offline
        assert (report_dir / parts.path).is_file(), link
        if parts.fragment.startswith("solution="):
            assert f'"key": "{parts.fragment.split("=", 1)[1]}"' in played, link
    validated = [s for s in finished[2] if s["validated"]][:3]
    assert {f"plot-{s['id']}.png" for s in validated} <= {Path(x).name for x in parser.links}


def test_index_ranks_solutions_and_counts_the_tree(report_dir, finished):
    """The index lists every solution in J order and a per-depth table of the tree."""
    text = (report_dir / "index.html").read_text(encoding="utf-8")
    positions = [text.index(f"<td>#{s['id']}</td>") for s in finished[2]]
    assert positions == sorted(positions)
    assert "Tree size per depth" in text and "<svg" in text


def test_every_family_links_its_best_playback(report_dir, finished):
    """The families table names each family of the validated solutions once, with a play
    link to its lowest-J solution (played even when outside the best N)."""
    text = (report_dir / "index.html").read_text(encoding="utf-8")
    assert "Behaviour families" in text
    best: dict[str, int] = {}
    for s in finished[2]:  # ranked best first
        if s["validated"]:
            best.setdefault(s["family"], s["id"])
    for name, sol_id in best.items():
        assert f"<td>{name}</td>" in text, name
        assert f'href="playback.html#solution={sol_id}">play #{sol_id}</a>' in text, name


def test_show_best_n_is_one_page_with_n_solutions(finished, tmp_path):
    """``show RUN --best 2`` writes one page holding the two best validated solutions."""
    db, run_id, sols = finished
    out = tmp_path / "best.html"
    args = ["show", str(run_id), "--best", "2", "--db", str(db), "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    best = [str(s["id"]) for s in sols if s["validated"]][:2]
    with open_page(out) as page:
        assert page.js("locoman.keys") == best
        page.js(f"locoman.select('{best[1]}')")
        assert page.js("locoman.solution") == best[1]
        assert page.errors == []


def test_unknown_run_is_one_line_exit_2(finished):
    """``report`` of a run that does not exist: one line on stderr, exit code 2."""
    db, _, _ = finished
    result = CliRunner().invoke(app, ["report", "999", "--db", str(db)])
    assert result.exit_code == 2 and "unknown run 999" in result.output


def _best_per_family(sols):
    best: dict[str, dict] = {}
    for s in sols:  # ranked best first
        if s["validated"] and s["has_trajectory"]:
            best.setdefault(s["family"], s)
    return best


def test_show_best_per_family_labels_one_playback_per_family(finished, tmp_path):
    """``show RUN --best-per-family``: one playback per behaviour family, its lowest-J
    solution, titled (and offered in the selector) by the family's name."""
    db, run_id, sols = finished
    best = _best_per_family(sols)
    out = tmp_path / "families.html"
    args = ["show", str(run_id), "--best-per-family", "--db", str(db), "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    with open_page(out, fragment="paused") as page:
        keys, titles = page.js("locoman.keys"), page.js("locoman.titles")
        options = page.js(
            "[...document.querySelectorAll('#lm-select option')].map((o) => o.textContent)"
        )
        assert page.errors == []
    assert keys == [str(s["id"]) for s in best.values()]
    assert [t.split(" · ")[0] for t in titles] == list(best)
    if len(best) > 1:
        assert options == titles


def test_show_best_per_family_ghosts_overlays_the_families(finished, tmp_path):
    """``--best-per-family --ghosts``: one playback, the best family's solution solid, each
    other family's best a translucent ghost with its own labelled timeline row."""
    db, run_id, sols = finished
    best = _best_per_family(sols)
    out = tmp_path / "ghosts.html"
    args = [
        "show",
        str(run_id),
        "--best-per-family",
        "--ghosts",
        "--db",
        str(db),
        "--out",
        str(out),
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    with open_page(out, fragment="paused") as page:
        state = page.js(
            """({keys: locoman.keys, overlays: locoman.overlays.map((o) => o.label),
                 rows: document.querySelectorAll('#lm-rows .lm-row').length})"""
        )
        assert page.errors == []
    first, *rest = best.values()
    assert state["keys"] == [str(first["id"])]
    assert [o.split(" · ")[0] for o in state["overlays"]] == [s["family"] for s in rest]
    assert state["rows"] == len(best)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--best", "2", "--best-per-family"], "exclude each other"),
        (["2", "--best-per-family"], "takes one RUN id"),
        (["--ghosts"], "--ghosts needs several solutions"),
    ],
)
def test_show_flag_clashes_exit_2_with_one_line(finished, tmp_path, args, needle):
    """Contradictory selections: one error line naming the clash, exit code 2, no page."""
    db, run_id, _ = finished
    out = tmp_path / "x.html"
    result = CliRunner().invoke(
        app, ["show", str(run_id), *args, "--db", str(db), "--out", str(out)]
    )
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], lines
    assert not out.exists()
