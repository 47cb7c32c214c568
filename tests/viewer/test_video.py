"""``locoman show … --out x.gif|x.mp4``: a video of a real solve's playback, rendered in
headless Chromium frame by frame and encoded with Pillow (gif) or imageio-ffmpeg (mp4)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from locoman.common.trajectory import Trajectory
from locoman.coordinator.cli import app
from locoman.viewer.video import frame_times, gif_delays
from tests.viewer.browser import require_browser

FPS, SIZE = 5, (320, 200)


def _export(lift_file, out, *extra):
    require_browser()
    args = ["show", str(lift_file), "--out", str(out), "--fps", str(FPS)]
    args += ["--size", f"{SIZE[0]}x{SIZE[1]}", *extra]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return result.output


def test_gif_has_one_frame_per_step_at_the_size_asked(lift_file, tmp_path):
    """A gif at 5 frames/s holds one frame per 0.2 s of motion and the end (frame_times),
    each 320×200, with delays that add up to the motion's length, and it loops."""
    from PIL import Image

    out = tmp_path / "lift.gif"
    output = _export(lift_file, out)
    duration = float(Trajectory.load(lift_file).t[-1])
    n = len(frame_times(duration, FPS, 1.0))
    assert f"{n} frames" in output
    with Image.open(out) as im:
        assert im.n_frames == n and im.size == SIZE
        assert im.info.get("loop") == 0
        delays = []
        for k in range(im.n_frames):
            im.seek(k)
            delays.append(im.info["duration"])
    assert delays == gif_delays(n, FPS)
    assert abs(sum(delays) / 1000 - n / FPS) < 0.011


def test_mp4_at_half_speed_has_twice_the_frames(lift_file, tmp_path):
    """An mp4 at speed 0.5 holds the frames of a motion twice as long, at 320×200 and 5 fps."""
    import imageio.v2 as imageio

    out = tmp_path / "lift.mp4"
    _export(lift_file, out, "--speed", "0.5")
    duration = float(Trajectory.load(lift_file).t[-1])
    n = len(frame_times(duration, FPS, 0.5))
    assert n >= 2 * len(frame_times(duration, FPS, 1.0)) - 2
    reader = imageio.get_reader(out, format="FFMPEG")
    try:
        meta = reader.get_meta_data()
        assert tuple(meta["size"]) == SIZE and meta["fps"] == pytest.approx(FPS)
        assert reader.count_frames() == n
    finally:
        reader.close()


def test_frame_times_step_and_end_on_the_motion():
    """Frame times step by speed/fps from 0 and end on the motion's last instant."""
    assert frame_times(1.0, 4, 1.0) == [0.0, 0.25, 0.5, 0.75, 1.0]
    times = frame_times(1.05, 4, 0.5)
    assert times[:3] == [0.0, 0.125, 0.25] and times[-1] == 1.05 and len(times) == 10
    assert sum(gif_delays(75, 15)) == 5000


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--out", "x.avi"], "must end in .html, .mp4 or .gif"),
        (["--out", "x.gif", "--size", "320"], "expected WIDTHxHEIGHT"),
        (["--out", "x.mp4", "--size", "321x200"], "must be even"),
    ],
)
def test_bad_video_arguments_exit_2_with_one_line(lift_file, tmp_path, monkeypatch, args, needle):
    """A video file of another kind or a bad --size: one error line, exit code 2, no file."""
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["show", str(lift_file), *args])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], lines
    assert list(tmp_path.iterdir()) == []


def test_plot_refuses_a_video_and_points_at_show(lift_file, tmp_path):
    """``plot --out x.gif``: one error line naming the plot's formats and ``show`` for a video."""
    result = CliRunner().invoke(app, ["plot", str(lift_file), "--out", str(tmp_path / "x.gif")])
    assert result.exit_code == 2
    assert ".png or .svg" in result.output and "locoman show" in result.output


def test_missing_chromium_is_one_line_exit_2(lift_file, tmp_path, monkeypatch):
    """A video without a Chromium at LOCOMAN_CHROMIUM: one error line naming it, exit 2, no file."""
    monkeypatch.setenv("LOCOMAN_CHROMIUM", str(tmp_path / "no-chromium"))
    out = tmp_path / "x.gif"
    result = CliRunner().invoke(app, ["show", str(lift_file), "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "a video needs Chromium" in lines[0] and "no-chromium" in lines[0]
    assert not out.exists()
