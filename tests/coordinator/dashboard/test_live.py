"""The dashboard in headless Chromium while a real coordinator and an instant-solver worker
search: the counts grow on the page without a reload, and two runs compare side by side."""

from __future__ import annotations

from contextlib import contextmanager

import pytest

from locoman.common.transport import free_local_endpoint
from locoman.coordinator.queue.runner import run_embedded
from tests.coordinator.dashboard.served import dashboard
from tests.e2e.cluster import Proc, locoman, progress, wait_until
from tests.viewer.browser import CHROMIUM, FLAGS, VIEWPORT, require_browser

CELL = "document.querySelector('#run-row-{run} td[data-f={field}]')"


@contextmanager
def browse(url: str):
    """A headless Chromium page that may reach the dashboard at ``url`` only; yields (page,
    errors, requests, loads): its script errors, the URLs it asked for, its loads."""
    require_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        try:
            context = browser.new_context(viewport=VIEWPORT)
            context.route("**/*", lambda r: r.continue_() if r.request.url.startswith(url)
                          else r.abort())  # fmt: skip
            page = context.new_page()
            errors, requests, loads = [], [], []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("request", lambda r: requests.append(r.url))
            page.on("load", lambda _p: loads.append(1))
            yield page, errors, requests, loads
        finally:
            browser.close()


def _count(page, run: int, field: str) -> int | None:
    text = page.evaluate(
        "([r, f]) => { const c = document.querySelector(`#run-row-${r} td[data-f=${f}]`);"
        " return c ? c.textContent : null; }",
        [run, field],
    )
    return None if text is None else int(text.split("/")[0])


@pytest.fixture
def live_run(tmp_path):
    """A database with a finished run 1 (the paper's rules) and a run 2 (the discovery
    rules, a large budget) that a coordinator process and an instant-solver worker
    process are searching; yields (db, 2)."""
    require_browser()
    db = tmp_path / "live.db"
    run_embedded("scenario1", iterations=15, workers=1, db=db, solver="instant",
                 timeout_s=60, search={"rules": "paper"})  # fmt: skip
    endpoint, cluster = free_local_endpoint(), ["--cluster", "dash"]
    coord = Proc("coordinator", "--db", str(db), "--listen", endpoint, *cluster)
    worker = None
    try:
        coord.wait_line(r"coordinator \w+: db ")
        worker = Proc("worker", "--count", "1", "--connect", endpoint, "--solver", "instant",
                      *cluster)  # fmt: skip
        out = locoman("submit", "scenario1", "--iterations", "100000", "--db", str(db))
        assert out.returncode == 0, out.stderr
        run_id = int(out.stdout)
        assert run_id == 2
        wait_until(lambda: progress(db, run_id)["iterations"] > 0, 60, "the run started")
        yield db, run_id
    finally:
        if worker is not None:
            worker.stop()
        coord.stop()


def test_counts_grow_live_and_two_runs_compare(live_run):
    """Without a reload the run's iterations and TO solves on the page grow as the worker
    solves; the comparison view lists run 1 and run 2 with their own rules; a click on a
    run and the verdict filter change what is shown, still without a reload."""
    db, run_id = live_run
    with dashboard(db) as (_proc, url), browse(url) as (page, errors, _requests, loads):
        page.goto(f"{url}#run={run_id}")
        page.wait_for_function(f"{CELL.format(run=run_id, field='iterations')} !== null")
        first = (_count(page, run_id, "iterations"), _count(page, run_id, "solutions"))
        polls = page.evaluate("window.dashboard.polls")
        page.wait_for_function(
            f"parseInt({CELL.format(run=run_id, field='iterations')}.textContent) > {first[0]}"
            f" && parseInt({CELL.format(run=run_id, field='solutions')}.textContent) > "
            f"{first[1]} && window.dashboard.polls > {polls} + 1",
            timeout=60000,
        )
        assert _count(page, run_id, "iterations") <= progress(db, run_id)["iterations"]
        assert loads == [1], "the page reloaded"
        title = page.text_content("#run-title")
        assert title.startswith(f"Run {run_id}: scenario1")
        assert page.text_content("#coordinator") == "live"
        assert page.evaluate("document.querySelectorAll('#curve-svg path').length") == 2
        # the comparison: run 1 against the live run, each with its own rules
        page.select_option("#cmp-a", "1")
        page.select_option("#cmp-b", str(run_id))
        page.wait_for_function(
            "document.querySelector('#cmp-head-a').textContent === 'run 1' && "
            f"document.querySelector('#cmp-head-b').textContent === 'run {run_id}'"
        )
        rules = page.locator("#compare tr[data-key=rules] td").all_text_contents()
        assert rules == ["paper", "discovery"]
        expansion = page.locator("#compare tr[data-key=expansion] td").all_text_contents()
        assert expansion == ["full", "widening"]
        assert page.locator("#compare tr[data-key=validated] td").count() == 2
        # a click selects the finished run; the verdict filter keeps its validated ones
        page.click("#run-row-1")
        page.wait_for_function(
            "document.querySelector('#run-title').textContent.startsWith('Run 1:')"
        )
        page.select_option("#f-verdict", "validated")
        page.wait_for_function(
            "(() => { const v = Array.from(document.querySelectorAll("
            "'#solutions tbody tr td:nth-child(2)'), td => td.textContent);"
            " return v.length > 0 && v.every(t => t === 'validated'); })()"
        )
        shown = page.locator("#solutions tbody tr").count()
        assert shown == progress(db, 1)["validated"]
        assert page.evaluate("location.hash") == "#run=1" and loads == [1]
        assert errors == [], errors


def test_an_unknown_run_in_the_address_falls_back_to_the_newest(two_runs):
    """``#run=99`` shows the error, then the newest run; the page asks its own server only."""
    with dashboard(two_runs) as (_proc, url), browse(url) as (page, errors, requests, _loads):
        page.goto(f"{url}#run=99")
        page.wait_for_function(
            "document.querySelector('#run-title').textContent.startsWith('Run 2:')"
        )
        assert page.evaluate("window.dashboard.error") is None
        assert any("unknown run 99" in e or "404" in e for e in errors), errors
        assert requests and all(r.startswith(url) for r in requests), requests
