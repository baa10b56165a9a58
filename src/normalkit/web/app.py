"""``normalkit studio``: the web application (FastAPI on uvicorn). Routes are documented at /openapi.json; they
live in :mod:`normalkit.web.routes`, one router per concern, and reach the session through a dependency
(:mod:`normalkit.web.studio`). Every map they make is made by :mod:`normalkit.ops`.

A local server is still a server: it answers only requests whose Host is the address it is bound to (or
localhost), refuses state-changing requests from other origins and without the page's token, caps uploads and
the cost of one request (the CLI's pixel limit and option ranges), drops preview requests that a newer one has
superseded, and never puts a request's text into a response header.
"""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.middleware.trustedhost import TrustedHostMiddleware

from ..errors import NormalkitError
from . import session as S
from .queries import validation_message
from .routes import ROUTERS
from .routes.pages import webgl_source
from .studio import MAX_UPLOAD_BYTES, Studio

__all__ = ["MAX_UPLOAD_BYTES", "create_app", "serve", "webgl_source"]


def create_app(session: S.Session, *, host: str = "127.0.0.1", port: int = 8765) -> FastAPI:
    """The studio's application for ``session``, answering as ``host:port`` (and loopback names) only."""
    app = FastAPI(title="normalkit studio", version="1", docs_url=None, redoc_url=None)
    app.state.studio = studio = Studio(session)
    allowed = sorted({host, "127.0.0.1", "localhost", "[::1]", "::1"})
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=allowed)
    app.add_middleware(_Guard, origins={f"http://{h}:{port}" for h in allowed}, token=session.token)

    @app.exception_handler(NormalkitError)
    async def bad_input(request: Request, exc: NormalkitError):  # noqa: ARG001
        # options by their API names (min_z), as the query spells them
        return JSONResponse({"error": str(exc)}, status_code=400)

    @app.exception_handler(RequestValidationError)
    async def bad_query(request: Request, exc: RequestValidationError):  # noqa: ARG001
        return JSONResponse({"error": validation_message(exc)}, status_code=422)  # the field's name first

    for router in ROUTERS:
        app.include_router(router)
    app.mount("/static", StaticFiles(directory=str(studio.static)), name="static")
    return app


class _Guard:
    """State-changing requests: same origin (or none, from a non-browser client) and the page's token. A plain
    ASGI middleware: Starlette's BaseHTTPMiddleware would copy every (streamed) response through a queue."""

    def __init__(self, app, *, origins: set[str], token: str):
        self.app, self.origins, self.token = app, origins, token

    async def __call__(self, scope, receive, send):
        if scope["type"] == "http" and scope["method"] not in ("GET", "HEAD"):
            headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
            origin = headers.get("origin")
            problem = None
            if origin is not None and origin not in self.origins:
                problem = "requests from other origins are refused"
            elif headers.get("x-normalkit-token") != self.token:
                problem = "missing or wrong token (reload the page)"
            if problem:
                await JSONResponse({"error": problem}, status_code=403)(scope, receive, send)
                return
        await self.app(scope, receive, send)


def serve(session: S.Session, *, host: str, port: int, ready=None) -> None:
    """Bind first (a port in use is a NormalkitError), then run uvicorn on that socket until Ctrl-C."""
    import socket

    import uvicorn

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise NormalkitError(f"--host {host} --port {port}: cannot listen there ({exc.strerror or exc})") from None
    sock.listen(128)
    bound = sock.getsockname()[1]
    app = create_app(session, host=host, port=bound)
    config = uvicorn.Config(app, log_level="warning", timeout_keep_alive=5, h11_max_incomplete_event_size=64 << 10,
                            limit_concurrency=64, server_header=False)
    server = uvicorn.Server(config)
    if ready is not None:
        ready(bound)
    server.run(sockets=[sock])
