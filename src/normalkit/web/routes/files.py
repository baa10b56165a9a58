"""The studio's state and files: images and the options' schema, uploads, ``check`` and ``convert`` of an
uploaded map (the same operations as the commands), and the PBR environment the 3D view lights with."""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import Response

from ...errors import NormalkitError
from ...generate.options import GenerateOptions
from ...generate.seamless import NOT_TILING
from ...io.images import INTEGER_BITS
from ...ops.maps import CheckOptions, ConvertOptions, map_suffixes
from ...options import from_model, schema
from .. import session as S
from ..queries import CheckQ, ConvertQ
from ..studio import StudioDep, read_body
from .meshes import MESHES

router = APIRouter()


@router.get("/api/state")
def state(st: StudioDep):
    """Images (id, name, size), the options' schema (what the page builds its controls from: name, kind,
    default, range or choices, help, control), the formats (with the integer depths each holds: none for a
    float format) and the meshes."""
    images = [{"id": e.id, "name": e.name, "width": int(e.pixels.shape[1]), "height": int(e.pixels.shape[0]),
               "upload": e.upload, "tiles": e.seam <= NOT_TILING}
              for e in st.session.images.values()]
    return {"images": images, "options": schema(GenerateOptions), "convert": schema(ConvertOptions),
            "formats": list(S.FORMATS), "meshes": list(MESHES),
            "format_bits": {f: list(INTEGER_BITS.get(suffix, ())) for f, suffix in S.FORMATS.items()},
            "maps": {m: [f for f, suffix in S.FORMATS.items() if suffix in map_suffixes(m)] for m in S.MAPS},
            "bake": None if st.session.bake is None else {"name": st.session.bake.name,
                                                         "maps": list(st.session.bake.files)}}


@router.get("/api/environment")
def environment():
    """The PBR path's built-in studio environment as the renderer uploads it: half-float RGBA levels
    (roughness k / 4), the SH irradiance and the split-sum table (half-float RG), base64."""
    import base64

    from ...pbr import brdf_lut
    from ...render.renderer import PBR_KEY_LUX, _studio, half_float_texels

    pre = _studio()

    def half(a: np.ndarray, channels: int) -> str:
        return base64.b64encode(half_float_texels(a, channels)).decode()

    lut = brdf_lut()
    return {"levels": [{"width": int(lv.shape[1]), "height": int(lv.shape[0]), "data": half(lv, 4)}
                       for lv in pre.levels],
            "sh": pre.sh.astype(float).reshape(-1).tolist(),
            "lut": {"size": int(lut.shape[0]), "data": half(lut, 2)}, "key_lux": PBR_KEY_LUX}


@router.post("/api/images")
async def upload(request: Request, st: StudioDep, name: str = "upload.png"):
    """Add an image (the request's body is the file). Decoded with the CLI's readers and pixel limit."""
    data = await read_body(request)
    entry = st.session.add_upload(name, data)
    return {"id": entry.id, "name": entry.name, "width": int(entry.pixels.shape[1]),
            "height": int(entry.pixels.shape[0])}


@router.delete("/api/images/{image_id}", status_code=204)
def remove(st: StudioDep, image_id: str):
    """Forget an upload and remove its file (the command line's and the built-in images stay)."""
    entry = st.session.get(image_id[:40])
    if not entry.upload:
        raise NormalkitError(f"image: {entry.name} is not an upload; only uploads can be removed", option="image")
    st.session.discard(entry)
    return Response(status_code=204)


def _named(entry: S.Entry, exc: NormalkitError) -> NormalkitError:
    """An error about an upload's temporary file, naming the file as the user sent it."""
    return NormalkitError(str(exc).replace(str(entry.path), entry.name), option=exc.option, file=entry.name)


async def _map_upload(request: Request, st, name: str) -> S.Entry:
    """An uploaded map for one tool: decoded as the commands read it, not kept among the page's images (the
    route discards it, its file and what it made, when it is done)."""
    entry = st.session.add_upload(name, await read_body(request), reuse=False)
    with st.session._lock:
        st.session.images.pop(entry.id, None)
    return entry


@router.post("/api/check")
async def check(request: Request, st: StudioDep, q: CheckQ):
    """``normalkit check`` of the uploaded normal map (the same operation, its JSON report)."""
    from ...ops import check as check_map

    options = from_model(CheckOptions, q)
    entry = await _map_upload(request, st, q.name)
    try:
        report = check_map(entry.path, None, options).report
    except NormalkitError as exc:
        raise _named(entry, exc) from None
    finally:
        st.session.discard(entry)
    report["file"] = entry.name
    return report


@router.post("/api/convert")
async def convert(request: Request, st: StudioDep, q: ConvertQ):
    """``normalkit convert`` of the uploaded normal map (flip green, renormalise, bit depth), as PNG."""
    from ...ops import convert as convert_map

    options = from_model(ConvertOptions, q)
    entry = await _map_upload(request, st, q.name)
    out = entry.path.with_name(f"{entry.path.stem}_{options.to or 'converted'}.png")
    try:
        result = convert_map(entry.path, out, options)
        data = out.read_bytes()
    except NormalkitError as exc:
        raise _named(entry, exc) from None
    finally:
        st.session.discard(entry)  # the upload and the converted file: nothing stays on disk
    headers = {"Content-Disposition": f'attachment; filename="{out.name}"'}
    if result.warnings:  # the warning the command prints (an untagged map that looks DirectX), as a fixed text
        headers["X-Normalkit-Warning"] = "untagged map that looks DirectX: say its convention if it is"
    return Response(data, media_type="image/png", headers=headers)
