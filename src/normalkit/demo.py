"""``normalkit demo``: the lecture's figures made from built-in procedural content.

Writes textures, their normal maps, flat vs normal-mapped previews under a moving light (a GIF),
and an ``index.html`` contact sheet with captions.
"""

from __future__ import annotations

import html
import time
from pathlib import Path
from typing import IO

import numpy as np

from .generate import normals_from_height
from .io import write_image, write_normal_map
from .shading import shade_plane
from .textures import bricks, rocks


def _light(angle: float, elevation: float = 35.0) -> np.ndarray:
    e = np.radians(elevation)
    return np.array([np.cos(angle) * np.cos(e), np.sin(angle) * np.cos(e), np.sin(e)], np.float32)


def _save_gif(path: Path, frames: list[np.ndarray]) -> None:
    from PIL import Image

    tmp = path.with_name(f".{path.name}.tmp")
    images = [Image.fromarray(f) for f in frames]
    images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=80, loop=0)
    tmp.replace(path)


def run_demo(out_dir: Path, *, size: int = 512, log: IO[str] | None = None) -> Path:
    """Make every figure in ``out_dir`` (created if needed); returns the path of ``index.html``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    figures: list[tuple[str, str]] = []  # (file, caption)
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if log is not None:
            print(f"[{time.perf_counter() - t0:6.1f}s] {msg}", file=log, flush=True)

    # strength ~ feature width in texels, so a dome's rim tilts by about 45 degrees at any size
    for name, (albedo, height), strength in (("rocks", rocks(size), size / 16), ("bricks", bricks(size), size / 64)):
        say(f"{name}: textures and normal map")
        normals = normals_from_height(height, strength=strength, kernel="sobel", edges="wrap")
        write_image(out_dir / f"{name}_albedo.png", np.round(albedo * 255).astype(np.uint8), overwrite=True)
        write_image(out_dir / f"{name}_height.png", np.round(height * 65535).astype(np.uint16), overwrite=True)
        write_normal_map(out_dir / f"{name}_normal.png", normals, overwrite=True)
        flat = np.zeros_like(normals)
        flat[..., 2] = 1.0
        light = _light(np.radians(135))
        side = np.concatenate([shade_plane(flat, albedo, light), shade_plane(normals, albedo, light)], axis=1)
        write_image(out_dir / f"{name}_flat_vs_mapped.png", side, overwrite=True)
        frames = [np.concatenate([shade_plane(flat, albedo, _light(a)), shade_plane(normals, albedo, _light(a))],
                                 axis=1)[::2, ::2] for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)]
        _save_gif(out_dir / f"{name}_moving_light.gif", frames)
        figures += [
            (f"{name}_albedo.png", f"{name}: colour texture (procedural, tileable)"),
            (f"{name}_height.png", f"{name}: height (16-bit)"),
            (f"{name}_normal.png", f"{name}: tangent-space normal map, Sobel, strength {strength:g}, OpenGL Y+"),
            (f"{name}_flat_vs_mapped.png", f"{name}: lit with the surface normal only (left) vs per-pixel "
             "normals from the map (right), same light"),
            (f"{name}_moving_light.gif", f"{name}: the light circles; only the mapped side responds"),
        ]
    index = out_dir / "index.html"
    cells = "\n".join(f'<figure><img src="{html.escape(f)}" loading="lazy"><figcaption>{html.escape(c)}'
                      "</figcaption></figure>" for f, c in figures)
    page = ("<!doctype html><meta charset=utf-8><title>normalkit demo</title><style>body{font-family:sans-serif;"
            "background:#222;color:#ddd}figure{display:inline-block;margin:8px;vertical-align:top;max-width:"
            "520px}img{max-width:520px;image-rendering:pixelated}</style><h1>normalkit: the lecture's "
            f"figures</h1>\n{cells}\n")
    tmp = index.with_name(".index.html.tmp")
    tmp.write_text(page)
    tmp.replace(index)
    say(f"wrote {len(figures)} figures")
    return index
