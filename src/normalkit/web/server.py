"""``normalkit studio``: a local web page with the options of ``generate`` and a live preview.

What Photoshop's "Generate Normal Map" offered: change strength, kernel, blur, detail, source, green
convention, and see the map and the lit result at once. The server is the standard library's
(``http.server``), bound to localhost; previews are computed at a reduced size with the same functions as
the CLI (the plane preview in NumPy, the sphere through the OpenGL renderer on its own thread).
"""

from __future__ import annotations

import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any
from urllib.parse import parse_qs, urlparse

import numpy as np

from ..errors import NormalkitError
from ..generate.options import DEFAULTS

PREVIEW_SIZE = 384
MAX_UPLOAD_BYTES = 64 << 20


class Studio:
    """The state behind the page: the current images, and the preview functions."""

    def __init__(self, image: np.ndarray | None = None, *, name: str = "upload"):
        from ..textures import bricks, rocks

        self.images: dict[str, np.ndarray] = {}
        for key, (albedo, _) in (("rocks", rocks(512)), ("bricks", bricks(512))):
            self.images[key] = np.round(albedo * 255).astype(np.uint8)
        if image is not None:
            self.images["upload"] = image
        self.name = name
        self._worker: Any = None  # a RenderWorker, started by the first sphere preview
        self._lock = threading.Lock()

    # ------------------------------------------------------------ the work
    def normals(self, q: dict[str, str], *, preview: bool) -> np.ndarray:
        from ..generate import height_from_image, normals_from_height

        key = q.get("texture", "rocks")
        if key not in self.images:
            raise NormalkitError(f"texture: no image {key!r} (upload one first)")
        img = self.images[key]
        scale = 1.0
        if preview and max(img.shape[:2]) > PREVIEW_SIZE:
            step = int(np.ceil(max(img.shape[:2]) / PREVIEW_SIZE))
            img = img[::step, ::step]
            scale = 1.0 / step  # slopes per texel grow when texels grow: keep the look of the full map
        height = height_from_image(img, source=q.get("source", "luminance"), invert=q.get("invert") == "1",
                                   blur=_number(q, "blur", 0.0) * scale)
        return normals_from_height(height, strength=_number(q, "strength", DEFAULTS.strength) * scale,
                                   kernel=q.get("kernel", "sobel"), scales=q.get("detail", "none"),
                                   min_z=_number(q, "min_z", 0.0))

    def preview_png(self, q: dict[str, str]) -> tuple[bytes, str]:
        from ..codec import encode
        from ..io.png import encode_png

        n = self.normals(q, preview=True)
        y = q.get("y", "opengl")
        from ..maps import flip_green

        shown_map = flip_green(n) if y == "directx" else n
        angle = np.radians(_number(q, "light", 135.0))
        light = np.array([np.cos(angle) * 0.82, np.sin(angle) * 0.82, 0.57])
        img = self.images[q.get("texture", "rocks")]
        albedo = _albedo(img, n.shape[:2])
        if q.get("preview", "plane") == "sphere":
            lit = self._sphere(albedo, n, light)
            info = "sphere: OpenGL, the map in tangent space"
        else:
            from ..shading import shade_plane

            flat = np.zeros_like(n)
            flat[..., 2] = 1
            lit = np.concatenate([shade_plane(flat, albedo, light), shade_plane(n, albedo, light)], axis=1)
            info = "plane: lit flat (left) and with the map (right)"
        tile = encode(shown_map)
        h = max(tile.shape[0], lit.shape[0])
        pad = lambda a: np.pad(a[..., :3], ((0, h - a.shape[0]), (0, 6), (0, 0)), constant_values=27)  # noqa: E731
        sheet = np.concatenate([pad(tile), pad(lit)], axis=1)[:, :-6]
        return encode_png(np.ascontiguousarray(sheet), compression=1), f"{info}; map {y}, {n.shape[1]}x{n.shape[0]}"

    def _sphere(self, albedo: np.ndarray, n: np.ndarray, light: np.ndarray) -> np.ndarray:
        from ..codec import encode
        from ..mesh import uv_sphere
        from ..render import Camera, Light, RenderSettings, RenderWorker
        from ..scene import ImageData, Instance, Material, Scene, TextureRef
        from ..tangents import compute_tangents

        with self._lock:
            if self._worker is None:
                self._worker = RenderWorker()
                self._sphere_mesh, _ = compute_tangents(uv_sphere(48, 96))
        mat = Material(base_color_texture=TextureRef(0, uv_scale=(2.0, 1.0)),
                       normal_texture=TextureRef(1, uv_scale=(2.0, 1.0)))
        scene = Scene(instances=[Instance(self._sphere_mesh.with_(material=0), np.eye(4))], materials=[mat],
                      images=[ImageData(b"", "", "albedo", albedo), ImageData(b"", "", "normal", encode(n))])
        settings = RenderSettings(size=(PREVIEW_SIZE, PREVIEW_SIZE), camera=Camera(eye=(0.0, 0.4, 3.3)),
                                  lights=[Light(vector=tuple(light))])
        return self._worker.render(scene, settings).result(timeout=120).pixels

    def close(self) -> None:
        if self._worker is not None:
            self._worker.close()


def _number(q: dict[str, str], key: str, default: float) -> float:
    try:
        v = float(q.get(key, default))
    except ValueError:
        raise NormalkitError(f"{key}: expected a number, got {q.get(key)!r}") from None
    if not np.isfinite(v):
        raise NormalkitError(f"{key}: expected a finite number, got {v}")
    return v


def _albedo(img: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The colour image as float sRGB at the preview's size (grey images become grey RGB)."""
    a = img[..., :3] if img.ndim == 3 else img[..., None]
    step = max(1, int(np.ceil(max(a.shape[:2]) / max(shape))))
    a = a[::step, ::step][: shape[0], : shape[1]]
    top = 65535.0 if a.dtype == np.uint16 else 255.0 if a.dtype == np.uint8 else 1.0
    a = a.astype(np.float32) / np.float32(top)
    return np.repeat(a, 3, axis=2) if a.shape[2] == 1 else a


def make_server(studio: Studio, host: str = "127.0.0.1", port: int = 8765) -> ThreadingHTTPServer:
    """An HTTP server for ``studio`` (port 0 picks a free port: ``server.server_address``)."""

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, fmt, *args):  # quiet: the page shows what happens
            pass

        def _send(self, status: int, body: bytes, ctype: str, extra: dict[str, str] | None = None) -> None:
            self.send_response(status)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            for k, v in (extra or {}).items():
                self.send_header(k, v)
            self.end_headers()
            self.wfile.write(body)

        def _query(self) -> dict[str, str]:
            return {k: v[-1] for k, v in parse_qs(urlparse(self.path).query).items()}

        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            route = urlparse(self.path).path
            try:
                if route == "/":
                    page = resources.files("normalkit.web").joinpath("studio.html").read_bytes()
                    self._send(HTTPStatus.OK, page, "text/html; charset=utf-8")
                elif route == "/api/preview":
                    png, info = studio.preview_png(self._query())
                    self._send(HTTPStatus.OK, png, "image/png", {"X-Normalkit-Info": info})
                elif route == "/api/download":
                    from ..codec import encode
                    from ..conventions import METADATA_KEY
                    from ..io.png import encode_png

                    q = self._query()
                    n = studio.normals(q, preview=False)
                    if q.get("y") == "directx":
                        from ..maps import flip_green

                        n = flip_green(n)
                    png = encode_png(encode(n), compression=6, text={METADATA_KEY: q.get("y", "opengl")})
                    self._send(HTTPStatus.OK, png, "image/png",
                               {"Content-Disposition": 'attachment; filename="normal.png"'})
                else:
                    self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain")
            except NormalkitError as exc:
                self._send(HTTPStatus.BAD_REQUEST, str(exc).encode(), "text/plain; charset=utf-8")

        def do_POST(self) -> None:  # noqa: N802
            if urlparse(self.path).path != "/api/image":
                self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain")
                return
            size = int(self.headers.get("Content-Length") or 0)
            if not 0 < size <= MAX_UPLOAD_BYTES:
                self._send(HTTPStatus.BAD_REQUEST, f"upload: expected 1 to {MAX_UPLOAD_BYTES} bytes, got {size}"
                           .encode(), "text/plain")
                return
            from ..io import decode_image_bytes

            try:
                img = decode_image_bytes(self.rfile.read(size), what="upload")
            except NormalkitError as exc:
                self._send(HTTPStatus.BAD_REQUEST, str(exc).encode(), "text/plain")
                return
            studio.images["upload"] = img[..., 0] if img.shape[2] == 1 else img
            self._send(HTTPStatus.OK, f"loaded {img.shape[1]}x{img.shape[0]}".encode(), "text/plain")

    return ThreadingHTTPServer((host, port), Handler)
