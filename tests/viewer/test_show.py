"""``locoman show`` on a real solve: one self-contained page that plays offline in Chromium."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

from coordinator.cli import app
from tests.viewer.browser import open_page

#: What the lift's timeline must say: each stage named by the interfaces that changed.
LIFT_BANDS = [
    "c0 start",
    "c1 left_hand→box_left, right_hand→box_right",
    "c2 box_bottom→free",
]
LIFT_FINAL = "c3 box_bottom→tabletop"
TORSO = '["locoman", "robot", "torso_link_0"]'


@pytest.fixture(scope="module")
def page_file(lift_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("show") / "lift.html"
    result = CliRunner().invoke(app, ["show", str(lift_file), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def loaded(page_file):
    """Page state at t = 0 and t = T: canvas pixels, torso position, timeline text, errors."""
    with open_page(page_file) as page:
        page.js("locoman.pause(); locoman.seek(0)")
        start = (
            page.canvas(),
            page.js(f"locoman.viewer.scene_tree.find({TORSO}).object.position.toArray()"),
        )
        page.js("locoman.seek(locoman.duration)")
        end = (
            page.canvas(),
            page.js(f"locoman.viewer.scene_tree.find({TORSO}).object.position.toArray()"),
        )
        bands = page.js(
            "[...document.querySelectorAll('#lm-timeline .lm-band')].map(b => b.textContent)"
        )
        final = page.js("document.getElementById('lm-final-label').textContent")
        yield {
            "start": start,
            "end": end,
            "bands": bands,
            "final": final,
            "errors": list(page.errors),
            "requests": list(page.requests),
        }


def test_page_is_one_small_file(page_file):
    """The page references no external resource and stays small enough to mail (< 4 MB)."""
    text = page_file.read_text(encoding="utf-8")
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", text)
    assert page_file.stat().st_size < 4_000_000


def test_no_javascript_errors_offline(loaded):
    """Loaded with the network disabled, the page raises no JavaScript error and fetches nothing."""
    assert loaded["errors"] == []
    assert all(url.startswith("file://") for url in loaded["requests"]), loaded["requests"]


def test_canvas_is_not_blank(loaded):
    """The 3-D view renders something: the canvas screenshot's pixels vary."""
    pixels, _ = loaded["start"]
    assert pixels.shape[0] > 200 and pixels.std() > 10.0


def test_robot_moves_between_start_and_end(loaded):
    """The screenshots at t = 0 and t = T differ, and the robot's torso has moved."""
    (a, torso_a), (b, torso_b) = loaded["start"], loaded["end"]
    changed = (np.abs(a - b).max(axis=2) > 30).mean()  # share of visibly changed pixels
    assert changed > 0.005, changed
    assert np.linalg.norm(np.subtract(torso_a, torso_b)) > 1e-3


def test_page_names_the_modes(loaded):
    """The timeline has one band per stage named by its changed interfaces, and the final mode."""
    assert loaded["bands"] == LIFT_BANDS
    assert LIFT_FINAL in loaded["final"]
