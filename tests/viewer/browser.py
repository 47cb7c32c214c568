"""Headless Chromium for the playback tests (Debian's ``chromium`` driven by playwright).

Outside CI a missing Chromium or playwright skips the test with the reason (``-ra``
prints it); under ``CI=true`` it fails: ``.ci/run`` installs Chromium.
"""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
#: No background traffic on a closed network; software WebGL (no GPU here).
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]  # fmt: skip
VIEWPORT = {"width": 1000, "height": 700}


def require_browser() -> None:
    """Skip (outside CI) or fail (CI) when Chromium or playwright is missing."""
    problems = []
    if not Path(CHROMIUM).exists():
        problems.append("Debian's chromium is not installed (apt-get install chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        problems.append("the playwright package is missing (pip install -e '.[test]')")
    if not problems:
        return
    reason = "; ".join(problems)
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI must run the browser tests: {reason}")
    print(f"skipping the browser test: {reason}")
    pytest.skip(reason)


class Page:
    """One loaded page: its errors, the requests it made, screenshots of the 3-D view."""

    def __init__(self, page) -> None:
        self.page = page
        self.errors: list[str] = []
        self.requests: list[str] = []
        page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        page.on("console", self._console)
        page.on("request", lambda r: self.requests.append(r.url))

    def _console(self, msg) -> None:
        if msg.type == "error":
            self.errors.append(f"console.error: {msg.text}")

    def js(self, expression: str):
        return self.page.evaluate(expression)

    def canvas(self) -> np.ndarray:
        """RGB pixels (h, w, 3) of the meshcat canvas, after two rendered frames."""
        from io import BytesIO

        from PIL import Image

        self.page.evaluate(
            "new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
        )
        png = self.page.locator("#meshcat-pane canvas").screenshot()
        return np.asarray(Image.open(BytesIO(png)).convert("RGB"), dtype=float)


@contextmanager
def open_page(path: Path, viewport: dict | None = None, fragment: str = ""):
    """Load ``path`` offline (no network: offline context, only file:// allowed) in a
    window of ``viewport`` (default VIEWPORT), with the URL fragment ``fragment``."""
    require_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        try:
            context = browser.new_context(viewport=viewport or VIEWPORT, offline=True)
            context.route(
                "**/*",
                lambda route: (
                    route.continue_() if route.request.url.startswith("file://") else route.abort()
                ),
            )
            page = Page(context.new_page())
            page.page.goto(path.resolve().as_uri() + (f"#{fragment}" if fragment else ""))
            page.page.wait_for_function("window.locoman && window.locoman.ready", timeout=30000)
            yield page
        finally:
            browser.close()
