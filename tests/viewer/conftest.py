"""The playback page of the real lift solve, written once for the viewer's tests."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from locoman.coordinator.cli import app


@pytest.fixture(scope="session")
def lift_page(lift_file, tmp_path_factory):
    """``locoman show`` of the lift trajectory file: one self-contained page."""
    out = tmp_path_factory.mktemp("show") / "lift.html"
    result = CliRunner().invoke(app, ["show", str(lift_file), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out
