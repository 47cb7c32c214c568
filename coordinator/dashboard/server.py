"""``locoman dashboard``: a local web page over a search database, read-only, live.

A Starlette app served by uvicorn (the ``viz`` extra). Routes, all ``GET``:

- ``/``: the page (``static/index.html``; its script and style from ``/static/``, no
  outside resource), which polls ``/api/state`` every second;
- ``/api/state?run=ID&verdict=all|validated|failed&family=NAME&a=ID&b=ID``: the
  ``data.State`` document (404 with ``{"error": …}`` for an unknown run, 400 for a bad
  parameter);
- ``/solution/ID``: the ``locoman show`` playback page of a solution, made on demand
  (``viewer.page``) and kept for the next request.

The database is opened by ``store.open_reader``: SQLite ``mode=ro`` with ``query_only``,
so nothing here can write it, and each request holds its read transaction only while it
reads (WAL readers never block the coordinator's writes).
"""

from __future__ import annotations

import functools
import html
import importlib
import socket
import sys
from pathlib import Path

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, HTMLResponse, JSONResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from locoman.common.errors import LocomanError, StoreError
from locoman.coordinator import reports, store
from locoman.coordinator.dashboard import data

STATIC = Path(__file__).with_name("static")
#: playback pages kept in memory (each ~2.5 MB)
PAGES_KEPT = 8
PORT_RANGE = (0, 65535)


def _int(request: Request, name: str) -> int | None:
    text = request.query_params.get(name)
    if text in (None, ""):
        return None
    if not text.isdigit():
        raise LocomanError(f"{name}={text!r}: not a run id")
    return int(text)


class Dashboard:
    """The app's state: one read-only engine on ``db``."""

    def __init__(self, db: str) -> None:
        self.db = str(db)
        self.engine = store.open_reader(db)
        self.kept = data.Kept()
        self._page = functools.lru_cache(maxsize=PAGES_KEPT)(self._render_solution)

    def close(self) -> None:
        self.engine.dispose()

    def check_run(self, run_id: int) -> None:
        """``StoreError`` unless ``run_id`` is a run of the database."""
        with self.engine.connect() as conn:
            store.get_run(conn, run_id)

    def state(self, request: Request) -> JSONResponse:
        try:
            a, b = _int(request, "a"), _int(request, "b")
            pair = (a, b) if a is not None and b is not None else None
            with self.engine.connect() as conn:
                doc = data.state(
                    conn,
                    self.db,
                    run_id=_int(request, "run"),
                    verdict=request.query_params.get("verdict", "all"),
                    family=request.query_params.get("family") or None,
                    pair=pair,
                    kept=self.kept,
                )
        except StoreError as exc:
            return JSONResponse({"error": str(exc)}, status_code=404)
        except LocomanError as exc:
            return JSONResponse({"error": str(exc)}, status_code=400)
        return JSONResponse(doc.to_json())

    def _render_solution(self, solution_id: int) -> str:
        page = importlib.import_module("locoman.viewer.page")
        with self.engine.connect() as conn:
            traj = reports.solution_trajectory(conn, solution_id)
            run_id = store.get_solution(conn, solution_id)["run_id"]
        title = f"solution #{solution_id} (run {run_id})"
        return page.render([page.Playback(str(solution_id), title, traj)], heading=title)

    def solution(self, request: Request) -> HTMLResponse:
        solution_id = request.path_params["solution_id"]
        try:
            text = self._page(solution_id)
        except LocomanError as exc:
            return HTMLResponse(f"<p>{html.escape(str(exc))}</p>", status_code=404)
        return HTMLResponse(text)


def make_app(db: str) -> Starlette:
    """The dashboard's app on ``db`` (``StoreError`` for a bad database, before serving)."""
    dash = Dashboard(db)

    async def index(_request: Request) -> FileResponse:
        return FileResponse(STATIC / "index.html")

    app = Starlette(
        routes=[
            Route("/", index),
            Route("/api/state", dash.state),
            Route("/solution/{solution_id:int}", dash.solution),
            Mount("/static", StaticFiles(directory=STATIC), name="static"),
        ]
    )
    app.state.dashboard = dash
    return app


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port`` (0: a free port); ``LocomanError`` when the
    address cannot be had."""
    low, high = PORT_RANGE
    if not low <= port <= high:
        raise LocomanError(f"--port {port}: must be in {low}..{high} (0: a free port)")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise LocomanError(f"--host {host}: {exc.strerror}") from None
    family, _, _, _, address = infos[0]
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(address)
    except OSError as exc:
        sock.close()
        raise LocomanError(f"--host {host} --port {port}: cannot listen ({exc.strerror})") from None
    sock.listen(64)
    return sock


def serve(db: str, host: str = "127.0.0.1", port: int = 8765, run_id: int | None = None) -> None:
    """Serve the dashboard until Ctrl-C; prints its address on stderr first."""
    import uvicorn

    app = make_app(db)
    dash: Dashboard = app.state.dashboard
    try:
        if run_id is not None:
            dash.check_run(run_id)
        sock = bind(host, port)
        shown = sock.getsockname()
        where = f"[{shown[0]}]" if ":" in shown[0] else shown[0]
        query = "" if run_id is None else f"#run={run_id}"
        sys.stderr.write(
            f"dashboard: http://{where}:{shown[1]}/{query} (read-only on {db}); Ctrl-C stops it\n"
        )
        sys.stderr.flush()
        config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off")
        try:
            uvicorn.Server(config).run(sockets=[sock])
        except KeyboardInterrupt:  # uvicorn stops serving, then re-raises the Ctrl-C it caught
            pass
        sys.stderr.write("dashboard: stopped\n")
    finally:
        dash.close()
