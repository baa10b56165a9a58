"""Make the pictures in docs/img (run: .venv/bin/python docs/make_figures.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from normalkit.codec import encode
from normalkit.generate import normals_from_height
from normalkit.io import write_image
from normalkit.shading import shade_plane
from normalkit.textures import bricks, rocks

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
    rows = []
    light = np.array([-0.57, 0.57, 0.59], np.float32)
    for (albedo, height), k in ((rocks(256), 16.0), (bricks(256), 4.0)):
        n = normals_from_height(height, strength=k)
        flat = np.zeros_like(n)
        flat[..., 2] = 1
        rows.append(np.concatenate([shade_plane(flat, albedo, light), shade_plane(n, albedo, light)], axis=1))
    write_image(OUT / "demo_flat_vs_mapped.png", np.concatenate(rows, axis=0), compression=9, overwrite=True)


if __name__ == "__main__":
    main()
