"""``normalkit studio``: the web application (FastAPI on uvicorn). Routes are documented at /openapi.json.

A local server is still a server: it answers only requests whose Host is the address it is bound to (or
localhost), refuses state-changing requests from other origins and without the page's token, caps uploads and
the cost of one request (the CLI's pixel limit and option ranges), drops preview requests that a newer one has
superseded, and never puts a request's text into a response header.
"""

from __future__ import annotations

import base64
import contextlib
import functools
import threading
from importlib import resources
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
from fastapi import FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles
from pydantic import Field
from starlette.middleware.trustedhost import TrustedHostMiddleware

from ..errors import NormalkitError
from ..generate.options import GenerateOptions
from ..ops.maps import CheckOptions, ConvertOptions
from ..options import declarations, from_model, query_model, schema
from . import session as S

MAX_UPLOAD_BYTES = 256 << 20
PREVIEW_SIZES = (256, 512, 1024, 2048, 4096, 8192, 16384)
MESHES = ("sphere", "cube", "cylinder", "torus", "plane")

_SHORT: dict[str, Any] = {"max_length": 200, "pattern": r"^[\x20-\x7e]*$"}
#: The query of every map route: the generate options (from their declarations) and the page's own fields.
MapQuery: Any = query_model(GenerateOptions, name="MapQuery", extra={
    "image": (str, Field("", description="image id (from /api/state or an upload)", **_SHORT)),
    "view": (str | None, Field(None, description="the page's view id: previews of one view supersede each other",
                               **_SHORT)),
    "seq": (int | None, Field(None, ge=0, description="the preview's sequence number in its view")),
    "max": (int | None, Field(None, description=f"reduced preview: longest side, one of {PREVIEW_SIZES}")),
    "format": (str, Field("png", description=f"download format: {', '.join(S.FORMATS)}", **_SHORT)),
})
ConvertQuery: Any = query_model(ConvertOptions, name="ConvertQuery", extra={
    "name": (str, Field("map.png", description="the uploaded file's name", **_SHORT))})
CheckQuery: Any = query_model(CheckOptions, name="CheckQuery", extra={
    "name": (str, Field("map.png", description="the uploaded file's name", **_SHORT))})
if TYPE_CHECKING:  # models made at run time: to a type checker they are Any
    Q = Any
    CheckQ = Any
    ConvertQ = Any
else:  # a route's parameters, as FastAPI reads them from the query string
    Q = Annotated[MapQuery, Query()]
    CheckQ = Annotated[CheckQuery, Query()]
    ConvertQ = Annotated[ConvertQuery, Query()]
_ALL_DECLARED = {o.name: o for cls in (GenerateOptions, ConvertOptions, CheckOptions) for o in declarations(cls)}


def validation_message(exc: RequestValidationError) -> str:
    """The first problem of a request, in the words of the option's declaration where it is one
    ("min_z: expected a number in [0, 1), got '1'"), else Pydantic's, with the field's name."""
    for problem in exc.errors():
        field = str(problem.get("loc", ("", "?"))[-1])
        o = _ALL_DECLARED.get(field)
        if o is not None and "input" in problem:
            try:
                o.parse(str(problem["input"]))
            except NormalkitError as ours:
                return str(ours)
        return f"{field}: {problem.get('msg', 'invalid')}"
    return "invalid request"


def webgl_source(name: str, defines: tuple[str, ...] = ()) -> str:
    """A shader of ``render/shaders`` for WebGL2: the same text, only the version and precision lines differ."""
    from ..render.programs import shader_source, with_defines

    text = with_defines(shader_source(name), defines).replace("#version 330 core\n", "", 1)
    return "#version 300 es\nprecision highp float;\nprecision highp int;\n" + text  # ES: the version line first


def _mesh_payload(mesh) -> dict:
    def b64(a, dtype):
        return base64.b64encode(np.ascontiguousarray(a, dtype).tobytes()).decode()

    return {"name": mesh.name, "vertices": len(mesh.positions), "triangles": len(mesh.faces),
            "position": b64(mesh.positions, "<f4"), "normal": b64(mesh.normals, "<f4"),
            "uv": b64(mesh.uvs[0], "<f4"), "tangent": b64(mesh.tangents, "<f4"),
            "index": b64(mesh.faces.reshape(-1), "<u4")}


@functools.lru_cache(maxsize=8)
def builtin_mesh(name: str):
    from ..mesh import cube, plane, torus, uv_sphere
    from ..tangents import compute_tangents

    if name not in MESHES:
        raise NormalkitError(f"mesh: expected one of {', '.join(MESHES)}, got {name[:20]!r}")
    make = {"sphere": lambda: uv_sphere(128, 256),  # 65,024 triangles
            "cube": lambda: cube(1.6), "torus": lambda: torus(0.9, 0.38),
            "plane": lambda: plane(2.0, 2.0), "cylinder": _cylinder}[name]
    mesh, _ = compute_tangents(make())
    return mesh.with_(name=name)


def _cylinder():
    from ..mesh import Mesh

    rows, cols = 2, 96
    a = np.linspace(0, 2 * np.pi, cols + 1)
    y = np.linspace(-0.9, 0.9, rows)
    pos = np.array([(np.sin(t) * 0.8, yy, np.cos(t) * 0.8) for yy in y[::-1] for t in a], np.float32)
    nrm = np.array([(np.sin(t), 0.0, np.cos(t)) for _ in y for t in a], np.float32)
    uv = np.array([(i / cols, r / (rows - 1)) for r in range(rows) for i in range(cols + 1)], np.float32)
    faces = []
    for i in range(cols):
        a0, b0 = i, i + cols + 1
        faces += [(a0, b0, a0 + 1), (a0 + 1, b0, b0 + 1)]
    return Mesh(positions=pos, faces=np.array(faces), normals=nrm, uvs=[uv * (3.0, 1.0)], name="cylinder")


def create_app(session: S.Session, *, host: str = "127.0.0.1", port: int = 8765) -> FastAPI:
    app = FastAPI(title="normalkit studio", version="1", docs_url=None, redoc_url=None)
    allowed = sorted({host, "127.0.0.1", "localhost", "[::1]", "::1"})
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=allowed)
    origins = {f"http://{h}:{port}" for h in allowed}
    latest: dict[str, int] = {}
    seq_lock = threading.Lock()
    static = resources.files("normalkit.web").joinpath("static")

    def error(status: int, message: str) -> JSONResponse:
        return JSONResponse({"error": message}, status_code=status)

    @app.exception_handler(NormalkitError)
    async def bad_input(request: Request, exc: NormalkitError):  # noqa: ARG001
        return error(400, str(exc))  # options by their API names (min_z), as the query spells them

    @app.exception_handler(RequestValidationError)
    async def bad_query(request: Request, exc: RequestValidationError):  # noqa: ARG001
        return error(422, validation_message(exc))  # the field's name first, as the query spells it

    app.add_middleware(_Guard, origins=origins, token=session.token)

    def superseded(q: Any) -> bool:
        """A preview request older than one already seen for the same view: drop it, nothing queues."""
        if not q.view or q.seq is None:
            return False
        with seq_lock:  # keyed by the page's own view id: another page (or a reload) has its own sequence
            if q.seq < latest.get(q.view, -1):
                return True
            if len(latest) > 1000:
                latest.clear()
            latest[q.view] = q.seq
        return False

    busy = {"n": 0}
    busy_lock = threading.Lock()

    @contextlib.contextmanager
    def cores_shared():
        """Concurrent requests share the cores: each one's kernels get cores / (requests running) threads, so
        eight clients do not start eight teams of threads that spin against each other."""
        import os

        import numba

        with busy_lock:
            busy["n"] += 1
            share = max(1, (os.cpu_count() or 1) // busy["n"])
        numba.set_num_threads(min(share, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
        try:
            yield
        finally:
            with busy_lock:
                busy["n"] -= 1

    def png(a: np.ndarray) -> Response:
        from ..io.png import encode_png

        # deflate level 0 (stored): on 127.0.0.1 bytes are free and compression is not
        return Response(encode_png(np.ascontiguousarray(a), compression=0), media_type="image/png",
                        headers={"Cache-Control": "no-store"})

    def size_of(q: Any) -> int | None:
        if q.max is None:
            return None
        if q.max not in PREVIEW_SIZES:
            raise NormalkitError(f"max: expected one of {', '.join(map(str, PREVIEW_SIZES))}", option="max")
        return int(q.max)

    @app.get("/", response_class=HTMLResponse)
    def page():
        text = static.joinpath("index.html").read_text(encoding="utf-8")
        return HTMLResponse(text.replace("{{TOKEN}}", session.token), headers={"Cache-Control": "no-store"})

    @app.get("/favicon.ico")
    def favicon():
        return Response(static.joinpath("favicon.svg").read_bytes(), media_type="image/svg+xml")

    @app.get("/shaders/{name}")
    def shader(name: str, defines: str = ""):
        """A GLSL file of the renderer, includes resolved, for WebGL2 (version and precision lines only differ)."""
        if name not in ("mesh.vert", "mesh.frag"):
            return error(404, "no such shader")
        words = tuple(d for d in defines.split(",") if d)
        if not all(d.replace("_", "").isalnum() and d.isupper() for d in words):
            raise NormalkitError("defines: expected upper-case names")
        return Response(webgl_source(name, words), media_type="text/plain")

    @app.get("/api/environment")
    def environment():
        """The PBR path's built-in studio environment as the renderer uploads it: half-float RGBA levels
        (roughness k / 4), the SH irradiance and the split-sum table (half-float RG), base64."""
        import base64

        from ..pbr import brdf_lut
        from ..render.renderer import PBR_KEY_LUX, _studio, half_float_texels

        pre = _studio()

        def half(a: np.ndarray, channels: int) -> str:
            return base64.b64encode(half_float_texels(a, channels)).decode()

        lut = brdf_lut()
        return {"levels": [{"width": int(lv.shape[1]), "height": int(lv.shape[0]), "data": half(lv, 4)}
                           for lv in pre.levels],
                "sh": pre.sh.astype(float).reshape(-1).tolist(),
                "lut": {"size": int(lut.shape[0]), "data": half(lut, 2)}, "key_lux": PBR_KEY_LUX}

    @app.get("/api/state")
    def state():
        """Images (id, name, size), the options' schema (what the page builds its controls from: name, kind,
        default, range or choices, help, control), the formats and the meshes."""
        images = [{"id": e.id, "name": e.name, "width": int(e.pixels.shape[1]), "height": int(e.pixels.shape[0])}
                  for e in session.images.values()]
        return {"images": images, "options": schema(GenerateOptions), "convert": schema(ConvertOptions),
                "formats": list(S.FORMATS), "meshes": list(MESHES)}

    @app.post("/api/images")
    async def upload(request: Request, name: str = "upload.png"):
        """Add an image (the request's body is the file). Decoded with the CLI's readers and pixel limit."""
        data = await _body(request)
        entry = session.add_upload(name, data)
        return {"id": entry.id, "name": entry.name, "width": int(entry.pixels.shape[1]),
                "height": int(entry.pixels.shape[0])}

    def the_map(q: Any, *, rgba: bool):
        """The map for the request's options (8 bits), or None when a newer request superseded it."""
        options = from_model(GenerateOptions, q)
        if superseded(q):
            return None
        entry = session.get(q.image)
        with cores_shared():
            return S.normals(entry, options, max_size=size_of(q), rgba=rgba)

    @app.get("/api/map.png")
    def map_png(q: Q):
        """The normal map for the options (8 bits, in the convention asked), full size unless ``max``."""
        n = the_map(q, rgba=False)
        return Response(status_code=204) if n is None else png(n)

    @app.get("/api/map.rgba")
    def map_rgba(q: Q):
        """The same map as /api/map.png, as raw RGBA bytes (alpha 255) with its size in two headers: no
        encoding here and no decoding in the page, which matters for a 4096² map (64 MB on 127.0.0.1)."""
        rgba = the_map(q, rgba=True)
        if rgba is None:
            return Response(status_code=204)
        h, w = rgba.shape[:2]
        view = memoryview(rgba).cast("B")
        step = 4 << 20  # 4 MB pieces straight from the array: no 64 MB copy into one bytes object

        def pieces():
            for i in range(0, len(view), step):
                yield view[i:i + step]

        return StreamingResponse(pieces(), media_type="application/octet-stream",
                                 headers={"Cache-Control": "no-store", "Content-Length": str(len(view)),
                                          "X-Normalkit-Width": str(w), "X-Normalkit-Height": str(h)})

    @app.get("/api/height.png")
    def height_png(q: Q):
        """The height the map is made from, as 8-bit grey."""
        from ..generate.height import to_unit_float
        from ..ops.maps import height_for

        options = from_model(GenerateOptions, q)
        if superseded(q):
            return Response(status_code=204)
        entry = session.get(q.image)
        h = to_unit_float(np.asarray(height_for(entry.pixels, options)))
        return png(np.round(np.clip(h, 0, 1) * 255).astype(np.uint8))

    @app.get("/api/albedo.png")
    def albedo_png(image: Annotated[str, Query(max_length=200)] = ""):
        """The image as 8-bit sRGB colour (for the lit views)."""
        a = session.get(image).pixels
        if a.dtype != np.uint8:
            a = np.round(np.clip(a / (65535.0 if a.dtype == np.uint16 else 1.0), 0, 1) * 255).astype(np.uint8)
        rgb = a[..., :3] if a.ndim == 3 and a.shape[2] >= 3 else np.repeat((a if a.ndim == 2 else a[..., 0])[..., None],
                                                                           3, axis=2)
        return png(rgb)

    @app.get("/api/download")
    def download(q: Q):
        """The file ``normalkit generate`` writes for these options (byte for byte), named <stem>_normal.<ext>."""
        data, name = S.download(session.get(q.image), from_model(GenerateOptions, q), q.format)
        media = {"png": "image/png", "tga": "image/x-tga", "tif": "image/tiff", "exr": "image/x-exr"}[q.format]
        return Response(data, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})

    @app.get("/api/command")
    def command(q: Q):
        """The equivalent command line."""
        return {"command": S.command_line(session.get(q.image), from_model(GenerateOptions, q), q.format)}

    def upload_named(entry: S.Entry, exc: NormalkitError) -> NormalkitError:
        return NormalkitError(str(exc).replace(str(entry.path), entry.name), option=exc.option, file=entry.name)

    @app.post("/api/check")
    async def check(request: Request, q: CheckQ):
        """``normalkit check`` of the uploaded normal map (the same operation, its JSON report)."""
        from ..ops import check as check_map

        options = from_model(CheckOptions, q)
        data = await _body(request)
        entry = session.add_upload(q.name, data)
        session.images.pop(entry.id, None)
        try:
            report = check_map(entry.path, None, options).report
        except NormalkitError as exc:
            raise upload_named(entry, exc) from None
        report["file"] = entry.name
        return report

    @app.post("/api/convert")
    async def convert(request: Request, q: ConvertQ):
        """``normalkit convert`` of the uploaded normal map (flip green, renormalise, bit depth), as PNG."""
        from ..ops import convert as convert_map

        options = from_model(ConvertOptions, q)
        data = await _body(request)
        entry = session.add_upload(q.name, data)
        session.images.pop(entry.id, None)
        out = entry.path.with_name(f"{entry.path.stem}_{options.to}.png")
        try:
            convert_map(entry.path, out, options)
        except NormalkitError as exc:
            raise upload_named(entry, exc) from None
        return Response(out.read_bytes(), media_type="image/png",
                        headers={"Content-Disposition": f'attachment; filename="{out.name}"'})

    @app.get("/api/mesh/{name}")
    def mesh(name: str):
        """A built-in mesh with MikkTSpace tangents, as base64 little-endian arrays."""
        return _mesh_payload(builtin_mesh(name))

    @app.post("/api/mesh")
    async def user_mesh(request: Request, name: str = "model.glb"):
        """The user's glTF/GLB/OBJ, all primitives merged in world space, tangents as ``normalkit tangents``."""
        import tempfile
        from pathlib import Path

        from ..mesh import vertex_normals
        from ..ops.meshes import scene_mesh
        from ..tangents import compute_tangents

        data = await _body(request)
        safe = S.safe_name(name)
        with tempfile.TemporaryDirectory(prefix="normalkit-mesh-") as tmp:
            path = Path(tmp) / safe
            path.write_bytes(data)
            try:
                m = scene_mesh(str(path), "model")
            except NormalkitError as exc:
                raise NormalkitError(str(exc).replace(str(path), safe)) from None
        if not m.uvs:
            raise NormalkitError(f"{safe}: has no texture coordinates, so a normal map cannot be placed on it")
        if m.normals is None:
            m = m.with_(normals=vertex_normals(m.positions, m.faces))
        if m.tangents is None:
            m, _ = compute_tangents(m)
        lo, hi = m.positions.min(axis=0), m.positions.max(axis=0)  # fit the view: centred, within radius 1
        centred = m.positions - (lo + hi) / 2
        scale = 1.0 / max(float(np.sqrt((centred * centred).sum(axis=1).max())), 1e-12)
        return _mesh_payload(m.with_(positions=centred * scale, name=safe))

    app.mount("/static", StaticFiles(directory=str(static)), name="static")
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


async def _body(request: Request) -> bytes:
    """The request's body, streamed, at most MAX_UPLOAD_BYTES."""
    length = request.headers.get("content-length")
    if length is not None and (not length.isdigit() or int(length) > MAX_UPLOAD_BYTES):
        raise NormalkitError(f"upload: at most {MAX_UPLOAD_BYTES >> 20} MB")
    chunks, total = [], 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > MAX_UPLOAD_BYTES:
            raise NormalkitError(f"upload: at most {MAX_UPLOAD_BYTES >> 20} MB")
        chunks.append(chunk)
    if not total:
        raise NormalkitError("upload: the request has no file in its body")
    return b"".join(chunks)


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
