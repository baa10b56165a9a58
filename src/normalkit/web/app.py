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
from .studio import MAX_UPLOAD_BYTES, Refused, Studio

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

    @app.exception_handler(Refused)
    async def refused(request: Request, exc: Refused):  # noqa: ARG001
        return JSONResponse({"error": str(exc)}, status_code=exc.status)

    @app.exception_handler(MemoryError)
    async def too_big(request: Request, exc: MemoryError):  # noqa: ARG001
        return JSONResponse({"error": "out of memory for this request: try a smaller image or preview size"},
                            status_code=503)

    @app.exception_handler(RequestValidationError)
    async def bad_query(request: Request, exc: RequestValidationError):  # noqa: ARG001
        return JSONResponse({"error": validation_message(exc)}, status_code=422)  # the field's name first

    for router in ROUTERS:
        app.include_router(router)
    app.mount("/static", StaticFiles(directory=str(studio.static)), name="static")
    return app


#: Headers on every response: no sniffing, no embedding by other sites, only this origin's scripts and fetches
SECURITY_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"cross-origin-resource-policy", b"same-origin"),
    (b"referrer-policy", b"no-referrer"),
    (b"content-security-policy", b"default-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
                                 b"script-src 'self'; style-src 'self'; object-src 'none'; base-uri 'none'; "
                                 b"frame-ancestors 'none'"),
]


class _Guard:
    """Every /api/ request carries the page's token (so another site's <img> or <script> cannot start work, and
    a GET that computes is as guarded as an upload); state-changing requests also come from the same origin (or
    none, from a non-browser client). Every response gets SECURITY_HEADERS, and /api/ responses ``no-store``.
    A plain ASGI middleware: Starlette's BaseHTTPMiddleware would copy every (streamed) response through a
    queue."""

    def __init__(self, app, *, origins: set[str], token: str):
        self.app, self.origins, self.token = app, origins, token

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        api = scope["path"].startswith("/api/")
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        problem = None
        origin = headers.get("origin")
        if scope["method"] not in ("GET", "HEAD") and origin is not None and origin not in self.origins:
            problem = "requests from other origins are refused"
        elif (api or scope["method"] not in ("GET", "HEAD")) and headers.get("x-normalkit-token") != self.token:
            problem = "missing or wrong token (reload the page)"

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                have = {k.lower() for k, _ in message.get("headers", [])}
                extra = [(k, v) for k, v in SECURITY_HEADERS if k not in have]
                if api and b"cache-control" not in have:
                    extra.append((b"cache-control", b"no-store"))
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        if problem:
            await JSONResponse({"error": problem}, status_code=403)(scope, receive, send_with_headers)
            return
        await self.app(scope, receive, send_with_headers)


#: Connections open at once (uvicorn answers 503 above it); idle ones close after HEADER_SECONDS, so a crowd of
#: them (half-sent headers, or nothing sent) cannot keep the page out for longer than that.
MAX_CONNECTIONS = 1024
HEADER_SECONDS = 5.0


def _protocol():
    """uvicorn's h11 protocol with a deadline for a request's headers: from the connection's start, and again
    after each response (where uvicorn's keep-alive timer stops at the first byte of the next request)."""
    from uvicorn.protocols.http.h11_impl import H11Protocol

    class HeaderDeadline(H11Protocol):
        _deadline = None

        def _arm(self) -> None:
            self._disarm()
            self._deadline = self.loop.call_later(HEADER_SECONDS, self._too_slow)

        def _disarm(self) -> None:
            if self._deadline is not None:
                self._deadline.cancel()
                self._deadline = None

        def _too_slow(self) -> None:
            self._deadline = None
            if not self.transport.is_closing():
                self.transport.close()

        def connection_made(self, transport):  # noqa: ANN001
            super().connection_made(transport)
            self._arm()

        def connection_lost(self, exc):  # noqa: ANN001
            self._disarm()
            super().connection_lost(exc)

        def handle_events(self) -> None:
            cycle = self.cycle
            super().handle_events()
            if self.cycle is not cycle:  # a whole request's headers arrived
                self._disarm()

        def on_response_complete(self) -> None:
            super().on_response_complete()
            self._arm()

    return HeaderDeadline


def make_server(session: S.Session, *, host: str, port: int):
    """The studio's uvicorn server, bound (a port in use is a NormalkitError) but not yet running: returns
    ``(server, socket, port)``; ``server.run(sockets=[socket])`` serves until ``server.should_exit``."""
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
                            limit_concurrency=MAX_CONNECTIONS, server_header=False, http=_protocol())
    return uvicorn.Server(config), sock, bound


def serve(session: S.Session, *, host: str, port: int, ready=None) -> None:
    """Bind first (a port in use is a NormalkitError), then run uvicorn on that socket until Ctrl-C."""
    server, sock, bound = make_server(session, host=host, port=port)
    if ready is not None:
        ready(bound)
    server.run(sockets=[sock])
