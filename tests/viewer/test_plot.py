"""``locoman plot``: one figure with a force trace per interface in contact and the mode bands."""

from __future__ import annotations

import re

import pytest
from typer.testing import CliRunner

from locoman.common.modes import Mode
from locoman.common.scenario_files import load_scenario
from locoman.common.trajectory import Trajectory
from locoman.coordinator.cli import app
from tests.workers.test_validate import resting


def _in_contact(traj: Trajectory) -> set[str]:
    """Interfaces not free in some stage c_0..c_{K-1} (read off the modes, not the plot)."""
    sc = traj.scenario_obj()
    modes = [Mode.parse(m, sc) for m in traj.modes[:-1]]
    return {s.interface for m in modes for s in m.states if not s.free}


def _ids(svg: str, prefix: str) -> list[str]:
    return re.findall(rf'id="{prefix}:([^"]+)"', svg)


def test_svg_has_traces_per_contact_and_bands(lift_file, tmp_path):
    """A real solve's SVG: normal and tangential trace per interface in contact, K bands, heights."""
    out = tmp_path / "lift.svg"
    result = CliRunner().invoke(app, ["plot", str(lift_file), "--out", str(out)])
    assert result.exit_code == 0, result.output
    svg = out.read_text(encoding="utf-8")
    traj = Trajectory.load(lift_file)
    expected = _in_contact(traj)
    for kind in ("normal", "tangential"):
        ids = _ids(svg, kind)
        assert sorted(ids) == sorted(expected), (kind, ids)
    bands = set(_ids(svg, "band"))
    assert bands == {f"c{k}" for k in range(traj.n_stages)}
    for gid in ("box_height", "box_speed", "com_height"):
        assert f'id="{gid}"' in svg


def test_png_output(lift_file, tmp_path):
    """``--out FILE.png`` writes a PNG image."""
    out = tmp_path / "lift.png"
    result = CliRunner().invoke(app, ["plot", str(lift_file), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_free_interfaces_get_no_trace():
    """Hands free in every stage get no force trace; feet and box bottom get one each."""
    from locoman.viewer.plot import figure

    sc = load_scenario("scenario1")
    traj = resting(sc, (0.75, 0.0, sc.table.top + 0.125))
    fig = figure(traj)
    normal = sorted(
        line.get_gid().split(":", 1)[1]
        for line in fig.axes[0].get_lines()
        if (line.get_gid() or "").startswith("normal:")
    )
    assert normal == ["box_bottom", "left_foot", "right_foot"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["plot", "missing.npz"], "no such trajectory file"),
        (["plot", "missing.npz", "--out", "x.pdf"], ".png or .svg"),
        (["show", "missing.npz", "--out", "x.png"], ".html"),
        (["show", "missing.npz"], "no such trajectory file"),
        (["show", "not-an-id"], "not a solution id"),
    ],
)
def test_bad_input_is_one_line_exit_2(args, needle, tmp_path, monkeypatch):
    """A missing file, a bad --out suffix or a bad id: one line on stderr, exit code 2."""
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0]


def test_viewer_imports_no_solver_and_no_database(tmp_path):
    """Rendering a page and a plot loads no coordinator, workers, SQLAlchemy or CasADi module."""
    import subprocess
    import sys

    sc = load_scenario("scenario1")
    path = tmp_path / "rest.npz"
    resting(sc, (0.75, 0.0, sc.table.top + 0.125)).save(path)
    code = (
        "import sys\n"
        "from common.trajectory import Trajectory\n"
        "from viewer import page, plot, report\n"
        f"t = Trajectory.load({str(path)!r})\n"
        "page.render([page.Playback('a', 'a', t)])\n"
        "plot.figure(t)\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "('coordinator', 'workers', 'sqlalchemy', 'casadi', 'zenoh')]\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
