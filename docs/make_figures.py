"""Make the pictures in docs/img (run: .venv/bin/python docs/make_figures.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from normalkit.codec import encode
from normalkit.generate import normals_from_height
from normalkit.io import write_image

OUT = Path(__file__).parent / "img"


def dome(size: int = 192) -> np.ndarray:
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size * 2 - 1
    return np.sqrt(np.clip(1 - (x * x + y * y) / 0.8, 0, None)).astype(np.float32)


def main() -> None:
    OUT.mkdir(exist_ok=True)
    h = dome()
    gl = encode(normals_from_height(h, strength=60, edges="clamp", y="opengl"))
    dx = encode(normals_from_height(h, strength=60, edges="clamp", y="directx"))
    gap = np.full((gl.shape[0], 8, 3), 255, np.uint8)
    write_image(OUT / "dome_opengl_directx.png", np.concatenate([gl, gap, dx], axis=1), compression=9,
                overwrite=True)
    # the README's 3D figures come from the demo itself
    import shutil
    import tempfile

    from normalkit.demo import run_demo

    with tempfile.TemporaryDirectory() as d:
        run_demo(Path(d), size=512)
        for name in ("sphere_flat_vs_mapped.png", "bake_high_vs_low.png", "pbr_metallic_roughness.png"):
            shutil.copyfile(Path(d) / name, OUT / name)
    helmet()


def helmet() -> None:
    """DamagedHelmet (theblueturtle_, CC BY-NC 4.0, Khronos sample models) as `normalkit render` draws it,
    Blinn-Phong beside PBR. Needs ../shared/assets (or $NORMALKIT_ASSETS); skipped without it."""
    import os

    from normalkit.cli.render import load_render_scene
    from normalkit.demo import _label, _side_by_side
    from normalkit.render import Camera, Renderer, RenderSettings

    root = Path(os.environ.get("NORMALKIT_ASSETS") or Path(__file__).resolve().parents[2] / "shared" / "assets")
    path = root / "gltf" / "DamagedHelmet.glb"
    if not path.is_file():
        print(f"skipped the helmet figure: {path} not found")
        return
    scene, _ = load_render_scene(str(path))
    r = Renderer()
    cam = Camera(eye=(1.2, 0.5, 3.3), target=(0.0, 0.0, 0.0))
    shots = [r.render(scene, RenderSettings(size=(420, 420), camera=cam, shading=sh)).pixels for sh in ("phong", "pbr")]
    write_image(OUT / "helmet_phong_vs_pbr.png", _side_by_side(
        _label(shots[0], "--shading phong: the lecture's lighting, metal and roughness ignored"),
        _label(shots[1], "--shading pbr (the default for glTF): metal, roughness, emission, occlusion")),
        compression=9, overwrite=True)
    r.release()


if __name__ == "__main__":
    main()
