"""``locoman show … --out x.mp4|x.gif``: a video of the playback page, rendered offline.

The page (``viewer.page``) is written to a temporary directory and loaded in headless
Chromium (Debian's ``chromium``, driven by playwright; an offline context that allows
``file://`` requests only) in a window of the frame size. The page's own clock stays
paused: frame i seeks to t_i = i · speed / fps [s] of the motion (``frame_times``: the
last frame is the motion's end) and screenshots the window, so the video shows what the
page shows (3-D view, time label, mode timeline, legend) at a fixed frame rate whatever
the renderer's speed. A page with several playbacks (``--best N``, ``--best-per-family``)
plays them one after the other. Encoding: mp4 is H.264 (yuv420p) through imageio and the
ffmpeg binary of the imageio-ffmpeg wheel; gif is Pillow's (one adaptive palette for all
frames, no dithering, looping).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
from io import BytesIO
from pathlib import Path

from PIL import Image
from playwright.sync_api import Error as PlaywrightError
from playwright.sync_api import sync_playwright

from locoman.common.errors import LocomanError
from locoman.viewer.page import Playback, write_show

VIDEO_SUFFIXES = (".mp4", ".gif")
#: Debian's Chromium (``LOCOMAN_CHROMIUM`` overrides the path).
CHROMIUM = "/usr/bin/chromium"
#: No background traffic; software WebGL (no GPU needed).
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]  # fmt: skip
MIN_SIZE, MAX_SIZE = 160, 3840
#: Colours of the gif's palette (of 256; one palette for all frames, see gif_palette).
GIF_COLORS = 255
_SETTLE = "new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"


def parse_size(text: str) -> tuple[int, int]:
    """``"960x540"`` → (960, 540) [px]; both even (H.264's 4:2:0) and in [160, 3840]."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not m:
        raise LocomanError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 960x540")
    w, h = int(m[1]), int(m[2])
    if not (MIN_SIZE <= w <= MAX_SIZE and MIN_SIZE <= h <= MAX_SIZE) or w % 2 or h % 2:
        raise LocomanError(
            f"--size {text}: width and height must be even, from {MIN_SIZE} to {MAX_SIZE} px"
        )
    return w, h


def frame_times(duration: float, fps: float, speed: float) -> list[float]:
    """Motion times [s] of the frames: i · speed / fps from 0, then the end ``duration``
    (a video of ``duration / speed`` seconds and one frame)."""
    step = speed / fps
    n = math.floor(duration / step + 1e-9)
    times = [i * step for i in range(n + 1)]
    if duration - times[-1] > 1e-9:
        times.append(duration)
    return times


def gif_delays(n: int, fps: float) -> list[int]:
    """Per-frame delays [ms] of a gif at ``fps``: gif delays are whole centiseconds, so
    they alternate (60, 70, 70 ms at 15 fps) and the video keeps its length."""
    ends = [round((i + 1) * 100 / fps) * 10 for i in range(n)]
    return [b - a for a, b in zip([0, *ends[:-1]], ends, strict=True)]


def _chromium() -> str:
    path = os.environ.get("LOCOMAN_CHROMIUM") or shutil.which("chromium") or CHROMIUM
    if not Path(path).exists():
        raise LocomanError(
            f"a video needs Chromium ({path} is missing): apt-get install chromium, "
            "or set LOCOMAN_CHROMIUM"
        )
    return path


def render_frames(
    page_file: Path, fps: float, speed: float, size: tuple[int, int]
) -> list[Image.Image]:
    """Screenshots (RGB, ``size``) of the page at the frame times of each playback in turn."""
    width, height = size
    frames = []
    with sync_playwright() as pw:
        try:
            browser = pw.chromium.launch(executable_path=_chromium(), args=FLAGS)
        except PlaywrightError as exc:
            first = str(exc).strip().splitlines()[0]
            raise LocomanError(f"cannot start Chromium for the video: {first}") from None
        try:
            context = browser.new_context(
                viewport={"width": width, "height": height}, device_scale_factor=1, offline=True
            )
            context.route(
                "**/*",
                lambda route: (
                    route.continue_() if route.request.url.startswith("file://") else route.abort()
                ),
            )
            page = context.new_page()
            page.goto(page_file.resolve().as_uri() + "#paused&video")
            page.wait_for_function("window.locoman && window.locoman.ready", timeout=60000)
            page.evaluate("locoman.pause()")
            for key in page.evaluate("locoman.keys"):
                page.evaluate(f"locoman.select({key!r})")
                for t in frame_times(page.evaluate("locoman.duration"), fps, speed):
                    page.evaluate(f"locoman.seek({t!r})")
                    page.evaluate(_SETTLE)
                    png = page.screenshot(type="png")
                    frames.append(Image.open(BytesIO(png)).convert("RGB"))
        finally:
            browser.close()
    return frames


def gif_palette(frames: list[Image.Image], samples: int = 8) -> Image.Image:
    """One palette of GIF_COLORS colours for every frame, from a montage of ``samples``
    frames spread over the video: the page's fixed colours (legend swatches, timeline)
    keep their colour in every frame, and frames without dithering compress better."""
    step = max(1, len(frames) // samples)
    picked = frames[::step][:samples]
    w, h = picked[0].size
    montage = Image.new("RGB", (w, h * len(picked)))
    for k, f in enumerate(picked):
        montage.paste(f, (0, h * k))
    return montage.quantize(colors=GIF_COLORS, method=Image.Quantize.MEDIANCUT)


def encode(frames: list[Image.Image], out: Path, fps: float) -> None:
    """Write ``frames`` as an mp4 (H.264) or a looping gif, by ``out``'s suffix."""
    if out.suffix.lower() == ".gif":
        palette = gif_palette(frames)
        indexed = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
        indexed[0].save(
            out,
            save_all=True,
            append_images=indexed[1:],
            duration=gif_delays(len(frames), fps),
            loop=0,
            disposal=1,
        )
        return
    try:
        import imageio.v2 as imageio
        import numpy as np
    except ImportError as exc:
        raise LocomanError(
            f"an mp4 needs imageio and imageio-ffmpeg ({exc.name} is missing): "
            "pip install -e '.[viz]'"
        ) from None
    writer = imageio.get_writer(
        out,
        format="FFMPEG",
        mode="I",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        quality=7,
        macro_block_size=2,
        ffmpeg_log_level="error",
    )
    try:
        for f in frames:
            writer.append_data(np.asarray(f))
    finally:
        writer.close()


def write_video(
    playbacks: list[Playback],
    out: str | os.PathLike,
    heading: str = "locoman",
    fps: float = 25.0,
    speed: float = 1.0,
    size: tuple[int, int] = (960, 540),
) -> int:
    """Render the playback page of ``playbacks`` to the video ``out`` (.mp4 or .gif);
    returns the number of frames."""
    out = Path(out)
    if out.suffix.lower() not in VIDEO_SUFFIXES:
        raise LocomanError(f"{out}: a video file must end in {' or '.join(VIDEO_SUFFIXES)}")
    if not out.parent.is_dir():
        raise LocomanError(f"{out}: cannot write (no directory {out.parent})")
    with tempfile.TemporaryDirectory(prefix="locoman-video-") as tmp:
        page_file = Path(tmp) / "page.html"
        write_show(playbacks, page_file, heading)
        frames = render_frames(page_file, fps, speed, size)
    try:
        encode(frames, out, fps)
    except OSError as exc:
        raise LocomanError(f"{out}: cannot write ({exc.strerror or exc})") from None
    return len(frames)
