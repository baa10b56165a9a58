"""The page, its icon, and the renderer's shaders for WebGL2."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import HTMLResponse, JSONResponse, Response

from ...errors import NormalkitError
from ..studio import StudioDep

router = APIRouter()


def webgl_source(name: str, defines: tuple[str, ...] = ()) -> str:
    """A shader of ``render/shaders`` for WebGL2: the same text, only the version and precision lines differ."""
    from ...render.programs import shader_source, with_defines

    text = with_defines(shader_source(name), defines).replace("#version 330 core\n", "", 1)
    return "#version 300 es\nprecision highp float;\nprecision highp int;\n" + text  # ES: the version line first


@router.get("/", response_class=HTMLResponse)
def page(st: StudioDep):
    text = st.static.joinpath("index.html").read_text(encoding="utf-8")
    return HTMLResponse(text.replace("{{TOKEN}}", st.session.token), headers={"Cache-Control": "no-store"})


@router.get("/favicon.ico")
def favicon(st: StudioDep):
    return Response(st.static.joinpath("favicon.svg").read_bytes(), media_type="image/svg+xml")


@router.get("/shaders/{name}")
def shader(name: str, defines: str = ""):
    """A GLSL file of the renderer, includes resolved, for WebGL2 (version and precision lines only differ)."""
    if name not in ("mesh.vert", "mesh.frag"):
        return JSONResponse({"error": "no such shader"}, status_code=404)
    words = tuple(d for d in defines.split(",") if d)
    if not all(d.replace("_", "").isalnum() and d.isupper() for d in words):
        raise NormalkitError("defines: expected upper-case names")
    return Response(webgl_source(name, words), media_type="text/plain")
