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
        for name in ("sphere_flat_vs_mapped.png", "bake_high_vs_low.png"):
            shutil.copyfile(Path(d) / name, OUT / name)


if __name__ == "__main__":
    main()
