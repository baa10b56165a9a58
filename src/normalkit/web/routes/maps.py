"""The map for the page's options (PNG or raw RGBA), the height it is made from, the image as colour, the
download (the bytes ``normalkit generate`` writes) and its command line."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Query
from fastapi.responses import Response, StreamingResponse

from ...errors import NormalkitError
from ...generate.options import GenerateOptions
from ...options import from_model
from .. import session as S
from ..queries import Q, preview_size
from ..studio import StudioDep, map_cost

router = APIRouter()
MEDIA = {"png": "image/png", "tga": "image/x-tga", "tif": "image/tiff", "exr": "image/x-exr",
         "dds": "image/vnd-ms.dds", "ktx2": "image/ktx2"}


def png(a: np.ndarray) -> Response:
    from ...io.png import encode_png

    # deflate level 0 (stored): on 127.0.0.1 bytes are free and compression is not
    return Response(encode_png(np.ascontiguousarray(a), compression=0), media_type="image/png",
                    headers={"Cache-Control": "no-store"})


def the_map(st: Any, q: Any, *, rgba: bool) -> np.ndarray | None:
    """The map for the request's options (8 bits), or None when a newer request superseded it."""
    options = from_model(GenerateOptions, q)
    size = preview_size(q)
    if st.superseded(q.view, q.seq):
        return None
    entry = st.session.get(q.image)
    with st.bounded(*map_cost(entry.pixels.shape, options, size), what="map"), st.cores_shared():
        return S.normals(entry, options, max_size=size, rgba=rgba)


def _notes(st: Any, q: Any) -> dict[str, str]:
    """The command's note for these options as a header (fixed words and a number: nothing of the request)."""
    from ...ops.maps import tiling_note

    entry = st.session.images.get(q.image)
    note = entry and tiling_note("the image", entry.seam, from_model(GenerateOptions, q))
    return {"X-Normalkit-Note": note} if note else {}


@router.get("/api/map.png")
def map_png(st: StudioDep, q: Q):
    """The normal map for the options (8 bits, in the convention asked), full size unless ``max``."""
    n = the_map(st, q, rgba=False)
    if n is None:
        return Response(status_code=204)
    response = png(n)
    response.headers.update(_notes(st, q))
    return response


@router.get("/api/map.rgba")
def map_rgba(st: StudioDep, q: Q):
    """The same map as /api/map.png, as raw RGBA bytes (alpha 255) with its size in two headers: no
    encoding here and no decoding in the page, which matters for a 4096² map (64 MB on 127.0.0.1)."""
    rgba = the_map(st, q, rgba=True)
    if rgba is None:
        return Response(status_code=204)
    h, w = rgba.shape[:2]
    view = rgba.data.cast("B")  # a view of the array itself
    step = 4 << 20  # 4 MB pieces straight from the array: no 64 MB copy into one bytes object

    def pieces():
        for i in range(0, len(view), step):
            yield view[i:i + step]

    return StreamingResponse(pieces(), media_type="application/octet-stream",
                             headers={"Cache-Control": "no-store", "Content-Length": str(len(view)),
                                      "X-Normalkit-Width": str(w), "X-Normalkit-Height": str(h), **_notes(st, q)})


@router.get("/api/height.png")
def height_png(st: StudioDep, q: Q):
    """The height the map is made from, as 8-bit grey; ``X-Normalkit-Height-Texels`` says how tall its white is
    in texels (the relief the normal map shows: strength x value, as ``generate --height`` writes it)."""
    from ...generate.height import to_unit_float
    from ...ops.maps import height_for

    options = from_model(GenerateOptions, q)
    if st.superseded(q.view, q.seq):
        return Response(status_code=204)
    entry = st.session.get(q.image)
    with st.bounded(*map_cost(entry.pixels.shape, options), what="height"):
        h = to_unit_float(np.asarray(height_for(entry.pixels, options)))
        r = png(np.round(np.clip(h, 0, 1) * 255).astype(np.uint8))
        r.headers["X-Normalkit-Height-Texels"] = f"{float(options.strength):g}"
        return r


@router.get("/api/albedo.png")
def albedo_png(st: StudioDep, image: Annotated[str, Query(max_length=200)] = ""):
    """The image as 8-bit sRGB colour (for the lit views)."""
    a = st.session.get(image).pixels
    if a.dtype != np.uint8:
        a = np.round(np.clip(a / (65535.0 if a.dtype == np.uint16 else 1.0), 0, 1) * 255).astype(np.uint8)
    grey = a if a.ndim == 2 else a[..., 0]
    rgb = a[..., :3] if a.ndim == 3 and a.shape[2] >= 3 else np.repeat(grey[..., None], 3, axis=2)
    return png(rgb)


@router.get("/api/download")
def download(st: StudioDep, q: Q):
    """The file ``normalkit generate`` writes for these options (byte for byte), named <stem>_normal.<ext>."""
    entry, options = st.session.get(q.image), from_model(GenerateOptions, q)
    with st.bounded(*map_cost(entry.pixels.shape, options, surface=q.map), what="download"):
        data, name = S.download(entry, options, q.format, q.map)
    return Response(data, media_type=MEDIA[q.format],
                    headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/api/command")
def command(st: StudioDep, q: Q):
    """The equivalent command line."""
    return {"command": S.command_line(st.session.get(q.image), from_model(GenerateOptions, q), q.format, q.map)}


@router.get("/api/surface.png")
def surface_png(st: StudioDep, q: Q):
    """A map of the same relief as the normal map, for the page's views: ``map`` height, ao or curvature, as
    8-bit grey (the download holds the file the command writes)."""
    from ...generate.height import to_unit_float
    from ...ops.maps import _surface_pixels, height_for

    if q.map not in S.MAPS or q.map == "normal":
        raise NormalkitError(f"map: expected one of {', '.join(S.MAPS[1:])}, got {q.map[:20]!r}", option="map")
    options = from_model(GenerateOptions, q).replace(bits=8)
    if st.superseded(q.view, q.seq):
        return Response(status_code=204)
    entry = st.session.get(q.image)
    with st.bounded(*map_cost(entry.pixels.shape, options, surface=q.map), what=q.map), st.cores_shared():
        unit = to_unit_float(np.asarray(height_for(entry.pixels, options)))
        pixels, _ = _surface_pixels(q.map, ".png", unit, options)
        if pixels.dtype != np.uint8:  # the height is 16-bit in its file
            pixels = (pixels >> 8).astype(np.uint8)
        return png(pixels)
