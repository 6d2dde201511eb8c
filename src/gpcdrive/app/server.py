"""The app's ASGI server (Starlette): the page, its static files and the JSON API.

Routes (every ``GET`` query parameter ``section.key=value`` is a ``--set`` override, parsed
exactly as the CLI parses it; keys under ``app.`` are options of the page, not config keys):

* ``/`` the page, ``/static/...`` its script and stylesheet (served from package data: no CDN);
* ``/api/design`` = ``gpcdrive design --json``, ``/api/simulate`` = ``gpcdrive simulate --json``;
* ``/api/views`` everything the page draws, in one response (``app.pi=1``: PI overlay);
* ``/api/schema`` the controls with the schema's ranges and units and the base values;
* ``/api/toml`` the configuration as TOML, ``/api/codegen?app.file=gpc.c`` the C code;
* ``POST /api/tune`` starts "tune from here" (``app.budget=quick|full``), ``/api/tune/<id>``
  polls it.

Bad input: HTTP 400 with the CLI's one line ``error: ...``. The API reads no file except the
``--config`` file, once, at start.
"""

from __future__ import annotations

import socket
import sys
import threading
import warnings
import webbrowser
from collections.abc import Callable
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import FileResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from gpcdrive.app import compute
from gpcdrive.app.schema import CONTROLS, control_spec, load_config, read_base
from gpcdrive.app.tuning import BUDGETS, TuneJobs
from gpcdrive.errors import GpcdriveError
from gpcdrive.jsonio import dumps

STATIC = Path(__file__).resolve().parent / "static"
"""Package data: the page and its assets."""

CSP = ("default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'; "
       "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'")
"""Content security policy of every response: nothing is loaded from another origin."""

C_FILES = ("gpc.h", "gpc.c")


def _json(obj: Any, headers: dict[str, str] | None = None) -> Response:
    return Response(dumps(obj), media_type="application/json", headers=headers)


def _bad(e: Exception) -> Response:
    return PlainTextResponse(f"error: {e}\n", status_code=400)


def _split(request: Request) -> tuple[list[tuple[str, str]], dict[str, str]]:
    overrides, options = [], {}
    for k, v in request.query_params.multi_items():
        if k.startswith("app."):
            options[k[4:]] = v
        else:
            overrides.append((k, v))
    return overrides, options


def create_app(config_path: str | Path | None = None) -> Starlette:
    """The ASGI application for the ``--config`` file ``config_path`` (default preset).

    Parameters
    ----------
    config_path : str or Path, optional
        TOML configuration the page starts from (read once, here).

    Returns
    -------
    Starlette

    Examples
    --------
    >>> app = create_app()
    >>> sorted(r.path for r in app.routes)[:2]
    ['/', '/api/codegen']
    """
    base = read_base(config_path)
    base_config = load_config(base, [])  # fails here (exit 2) on a bad --config
    jobs = TuneJobs()
    label = str(config_path) if config_path is not None else "preset kiel2010"

    def api(fn: Callable[[Any, dict[str, str]], Response]) -> Callable[[Request], Any]:
        async def endpoint(request: Request) -> Response:
            overrides, options = _split(request)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    resp = fn(load_config(base, overrides), options)
                except (GpcdriveError, ValueError) as e:  # the CLI's exit-2 cases
                    return _bad(e)
            msgs = sorted({f"warning: {w.message}" for w in caught})
            if msgs:
                resp.headers["X-Gpcdrive-Warnings"] = " | ".join(msgs).encode(
                    "ascii", "replace").decode()
            return resp
        return endpoint

    def design(c: Any, _o: dict[str, str]) -> Response:
        return _json(compute.design_json(c))

    def simulate(c: Any, _o: dict[str, str]) -> Response:
        return _json(compute.simulate_json(c))

    def views(c: Any, o: dict[str, str]) -> Response:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            v = compute.views(c, pi_overlay=o.get("pi", "0") in ("1", "true"))
        v["warnings"] = sorted({str(w.message) for w in caught})
        return _json(v)

    def toml(c: Any, o: dict[str, str]) -> Response:
        head = f"# gpcdrive configuration exported by `gpcdrive app` (from {label})\n"
        return PlainTextResponse(head + c.to_toml(), headers={
            "Content-Disposition": 'attachment; filename="gpcdrive.toml"'})

    def codegen(c: Any, o: dict[str, str]) -> Response:
        name = o.get("file", "")
        files = compute.c_code(c)
        if name not in files:
            raise ValueError(f"app.file = {name!r} is invalid: allowed one of "
                             + ", ".join(repr(f) for f in files))
        return PlainTextResponse(files[name], headers={
            "Content-Disposition": f'attachment; filename="{name}"'})

    def tune_start(c: Any, o: dict[str, str]) -> Response:
        budget = o.get("budget", "quick")
        return _json({"job": jobs.start(c, budget), "budget": budget})

    async def schema(_request: Request) -> Response:
        return _json({"source": label, "budgets": list(BUDGETS),
                      "controls": [control_spec(ctl, base_config) for ctl in CONTROLS]})

    async def tune_status(request: Request) -> Response:
        st = jobs.status(request.path_params["job"])
        return _json(st) if st["state"] != "unknown" else Response(
            dumps(st), status_code=404, media_type="application/json")

    async def index(_request: Request) -> Response:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    routes = [
        Route("/", index),
        Route("/api/schema", schema),
        Route("/api/design", api(design)),
        Route("/api/simulate", api(simulate)),
        Route("/api/views", api(views)),
        Route("/api/toml", api(toml)),
        Route("/api/codegen", api(codegen)),
        Route("/api/tune", api(tune_start), methods=["POST"]),
        Route("/api/tune/{job}", tune_status),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    return Starlette(routes=routes, middleware=[Middleware(SecurityHeaders)])


class SecurityHeaders:
    """ASGI middleware adding :data:`CSP` and ``nosniff`` to every HTTP response."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Any) -> None:
            if message["type"] == "http.response.start":
                message.setdefault("headers", [])
                message["headers"] = list(message["headers"]) + [
                    (b"content-security-policy", CSP.encode()),
                    (b"x-content-type-options", b"nosniff")]
            await send(message)

        await self.app(scope, receive, send_with_headers)


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (``port`` 0: any free port).

    Raises :class:`~gpcdrive.errors.GpcdriveError` naming ``--host``/``--port`` if it cannot
    bind.

    Examples
    --------
    >>> s = bind("127.0.0.1", 0); s.getsockname()[1] > 0
    True
    >>> s.close()
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as e:
        sock.close()
        raise GpcdriveError(f"--host {host!r} --port {port}: cannot listen there "
                            f"({e.strerror})") from None
    sock.listen(128)
    return sock


def serve(config_path: str | Path | None = None, host: str = "127.0.0.1", port: int = 8050,
          open_browser: bool = True, log: Callable[[str], None] | None = None) -> None:
    """Build the app, warm the numba kernels up, listen on ``host:port`` and serve until
    interrupted (Ctrl+C / SIGTERM).

    Parameters
    ----------
    config_path : str or Path, optional
        ``--config`` file.
    host : str
        Interface to bind (default loopback only).
    port : int
        TCP port (0: any free port; the URL printed says which).
    open_browser : bool
        Open the page in the default browser once listening.
    log : callable, optional
        Where the start-up line goes (default: stdout).
    """
    import uvicorn  # noqa: PLC0415  (heavy; only when serving)

    app = create_app(config_path)
    warm_s = compute.warm_up()
    sock = bind(host, port)
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{sock.getsockname()[1]}/"
    (log or (lambda m: print(m, flush=True)))(
        f"gpcdrive app: serving {url} (kernels ready in {warm_s:.1f} s; Ctrl+C to stop)")
    if open_browser:
        threading.Timer(0.5, webbrowser.open, args=(url,)).start()
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="off",
                                           access_log=False))
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
        sys.stdout.flush()
