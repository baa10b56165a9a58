"""``normalkit demo``: the lecture's figures, rendered from built-in procedural content.

Textures and their normal maps first (made by ``generate``), then the 3D figures (OpenGL): the sphere
of rocks lit flat vs normal-mapped, the brick wall as two triangles plus a map vs real per-brick
geometry (and three times longer by UV scale alone), the cube with one map on every face used as
world space (wrong) vs tangent space (right), the T/B/N debug views, and a moving light. Everything
lands in one folder with an ``index.html`` contact sheet.
"""

from __future__ import annotations

import html
import time
from pathlib import Path
from typing import IO

import numpy as np

from . import scenes
from .io import write_image, write_normal_map
from .textures import bricks, rocks

LIGHT = (-0.6, 0.7, 0.6)


def _save_gif(path: Path, frames: list[np.ndarray], ms: int = 80) -> None:
    from PIL import Image

    tmp = path.with_name(f".{path.name}.tmp")
    images = [Image.fromarray(f) for f in frames]
    images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=ms, loop=0)
    tmp.replace(path)


def _label(img: np.ndarray, text: str) -> np.ndarray:
    """Draw a caption strip under an image (Pillow's default font)."""
    from PIL import Image, ImageDraw

    h, w = img.shape[:2]
    canvas = Image.new("RGB", (w, h + 22), (24, 24, 24))
    canvas.paste(Image.fromarray(np.ascontiguousarray(img[..., :3])), (0, 0))
    ImageDraw.Draw(canvas).text((6, h + 5), text, fill=(230, 230, 230))
    return np.asarray(canvas)


def _side_by_side(*panels: np.ndarray) -> np.ndarray:
    h = max(p.shape[0] for p in panels)
    padded = [np.pad(p, ((0, h - p.shape[0]), (0, 4), (0, 0)), constant_values=24) for p in panels]
    return np.concatenate(padded, axis=1)[:, :-4]


def _pbr_grid(renderer, cell: int = 128) -> np.ndarray:
    """5 x 5 spheres: metallic (rows) x roughness (columns), each drawn on its own."""
    from .mesh import uv_sphere
    from .render import Camera, RenderSettings
    from .scene import Instance, Material, Scene

    mesh = uv_sphere(48, 96).with_(material=0)
    rows = []
    for i in range(5):
        row = []
        for j in range(5):
            sc = Scene(instances=[Instance(mesh, np.eye(4))],
                       materials=[Material(base_color=(0.9, 0.45, 0.2, 1.0), metallic=i / 4, roughness=j / 4)])
            s = RenderSettings(size=(cell, cell), camera=Camera(eye=(0.0, 0.0, 3.4), fov=40.0), shading="pbr",
                               background=(0.1, 0.1, 0.1))
            row.append(renderer.render(sc, s).pixels[..., :3])
        rows.append(np.concatenate(row, axis=1))
    return np.concatenate(rows, axis=0)


def run_demo(out_dir: Path, *, size: int = 512, log: IO[str] | None = None) -> Path:
    """Make every figure in ``out_dir`` (created if needed); returns the path of ``index.html``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    figures: list[tuple[str, str, str]] = []  # (section, file, caption)
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if log is not None:
            print(f"[{time.perf_counter() - t0:6.1f}s] {msg}", file=log, flush=True)

    def save(name: str, img: np.ndarray, section: str, caption: str) -> None:
        write_image(out_dir / name, np.ascontiguousarray(img[..., :3]), compression=6, overwrite=True)
        figures.append((section, name, caption))

    # -------------------------------------------------------------- textures (the 2D part)
    say("textures and their normal maps")
    from .generate import normals_from_height

    for kind, (albedo, height), k in (("rocks", rocks(size), size / 16), ("bricks", bricks(size), size / 64)):
        write_image(out_dir / f"{kind}_height.png", np.round(height * 65535).astype(np.uint16), overwrite=True)
        write_normal_map(out_dir / f"{kind}_normal.png", normals_from_height(height, strength=k), overwrite=True)
        save(f"{kind}_albedo.png", np.round(albedo * 255).astype(np.uint8), "Textures",
             f"{kind}: colour texture (procedural, tileable)")
        figures.append(("Textures", f"{kind}_normal.png", f"{kind}: its tangent-space normal map (Sobel, strength "
                        f"{k:g}, OpenGL Y+), from the height {kind}_height.png"))

    # -------------------------------------------------------------- 3D figures
    from .render import Camera, Light, Renderer, RenderSettings

    r = Renderer()
    say(f"renderer: {r.info}")
    light = [Light(vector=LIGHT)]

    def shot(scene, name: str, *, w: int = 420, h: int = 360, **kw) -> np.ndarray:
        eye, target = scenes.CAMERAS[name]
        cam = kw.pop("camera", None) or Camera(eye=eye, target=target)
        return r.render(scene, RenderSettings(size=(w, h), camera=cam, lights=kw.pop("lights", light), **kw)).pixels

    say("rocks sphere: flat vs normal-mapped")
    sphere = scenes.rocks_sphere(size=size)
    tris = len(sphere.instances[0].mesh.faces)
    flat = shot(sphere, "rocks-sphere", normals="vertex")
    mapped = shot(sphere, "rocks-sphere")
    save("sphere_flat_vs_mapped.png", _side_by_side(_label(flat, f"what we have: {tris} triangles, no map"),
                                                    _label(mapped, f"what we want: the same {tris}, plus a map")),
         "Per-pixel normals", "The only shape information on the left is the sphere itself: each rock is lit as a "
         "flat decal. On the right the normal map bends the normal per pixel, and every rock looks rounded.")
    frames = []
    for a in np.linspace(0, 2 * np.pi, 24, endpoint=False):
        lt = [Light(vector=(np.cos(a), 0.5, np.sin(a) + 0.3))]
        black = (0.0, 0.0, 0.0)  # a GIF has no partial alpha: the edges composited over black
        frames.append(_side_by_side(shot(sphere, "rocks-sphere", w=240, h=200, normals="vertex", lights=lt,
                                         background=black),
                                    shot(sphere, "rocks-sphere", w=240, h=200, lights=lt, background=black))[..., :3])
    _save_gif(out_dir / "sphere_moving_light.gif", frames)
    figures.append(("Per-pixel normals", "sphere_moving_light.gif", "A light circles the sphere: only the "
                    "normal-mapped rocks (right) answer it with moving highlights and shadows."))

    say("brick wall: two triangles + map vs per-brick geometry")
    wall = scenes.brick_wall(size=size)
    real = scenes.brick_wall_real(size=size)
    n2, nr = len(wall.instances[0].mesh.faces), len(real.instances[0].mesh.faces)
    oblique = Camera(eye=(1.9, 0.5, 2.4), target=(0.0, 0.0, 0.0))
    a1 = shot(wall, "brick-wall", camera=oblique)
    b1 = shot(real, "brick-wall-geometry", camera=oblique)
    save("wall_map_vs_geometry.png", _side_by_side(_label(a1, f"1. two triangles + textures ({n2} triangles)"),
                                                   _label(b1, f"2. geometry per brick ({nr} triangles)")),
         "More detail with the same geometry", "Both cover about the same pixels. The left is two triangles with a "
         "colour texture and a normal map; the right models every brick.")

    long_wall = scenes.brick_wall(uv_scale=3.0, size=size)
    long_real = scenes.brick_wall_real(repeat=3, size=size)
    a3 = shot(long_wall, "brick-wall", w=840, h=240, camera=Camera(eye=(0, 0, 4), target=(0, 0, 0), ortho=1.1))
    b3 = shot(long_real, "brick-wall-geometry", w=840, h=240, camera=Camera(eye=(0, 0, 4), target=(0, 0, 0), ortho=1.1))
    n3, nr3 = len(long_wall.instances[0].mesh.faces), len(long_real.instances[0].mesh.faces)
    save("wall_three_times_longer.png", np.concatenate([
        _label(a3, f"still {n3} triangles: just scale the UVs (x3)"),
        _label(b3, f"triple the geometry: {nr3} triangles")], axis=0),
         "More detail with the same geometry", "The wall three times longer. The mapped wall keeps its two "
         "triangles (UVs scaled by 3); the modelled wall needs three times the triangles.")


    say("cube: the same map on every face, world space vs tangent space")
    cube = scenes.cube_scene(size=size)
    lt = [Light(vector=(1.0, 0.3, 0.2))]
    wrong = shot(cube, "cube", normals="world-space", lights=lt)
    right = shot(cube, "cube", lights=lt)
    save("cube_world_vs_tangent.png", _side_by_side(_label(wrong, "wrong: the map used as world-space normals"),
                                                    _label(right, "right: tangent space, through the TBN matrix")),
         "Tangent space", "The same normal map on each face. Read as world-space normals (left), every pixel points "
         "the same way whatever its face: every face shows the same pattern, lit as if it faced the viewer. Taken to "
         "world space with each face's tangent, bitangent and normal (right), only the face toward the light (+X) is "
         "lit, and the bumps follow each face.")

    say("TBN debug views")
    views = []
    for aov, cap in (("tangent", "T (tangent, along +u)"), ("bitangent", "B = w cross(N, T)"),
                     ("normal", "N after the map"), ("uv", "UV")):
        res = r.render(sphere, RenderSettings(size=(240, 240), camera=Camera(eye=scenes.CAMERAS["rocks-sphere"][0]),
                                              aov=aov))
        rgb = res.pixels[..., :3] if aov == "uv" else (res.pixels[..., :3] + 1) / 2
        img = np.where(res.mask[..., None], np.round(np.clip(rgb, 0, 1) * 255), 24).astype(np.uint8)
        views.append(_label(img, cap))
    save("tbn_debug.png", _side_by_side(*views), "Tangent space",
         "The frame as colours (x, y, z -> r, g, b): the tangent follows u around the sphere, the bitangent points "
         "to the image top (north), and the mapped normal carries the rocks.")

    say("baking: a high-poly panel onto two triangles")
    from .bake import bake_normals
    from .bake.examples import panel_pair
    from .mesh import Mesh
    from .scene import ImageData, Instance, Material, Scene, TextureRef
    from .tangents import compute_tangents

    high, low = panel_pair(resolution=256)
    low, _ = compute_tangents(low)
    baked = bake_normals(high, low, size=size, extrusion=0.1, max_distance=0.1)
    write_normal_map(out_dir / "panel_baked_normal.png", baked.normals, overwrite=True)
    grey = Material(name="steel", base_color=(0.55, 0.56, 0.6, 1.0))

    def one(mesh: Mesh, mat: Material, images: list[ImageData]) -> Scene:
        return Scene(instances=[Instance(mesh.with_(material=0), np.eye(4))], materials=[mat], images=images)

    from .codec import encode

    panel = one(low, Material(name="steel", base_color=grey.base_color, normal_texture=TextureRef(0)),
                 [ImageData(b"", "", "baked", encode(baked.normals))])
    view = Camera(eye=(1.6, -1.5, 2.2), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0))
    lt = [Light(vector=(-0.5, 0.8, 0.7))]
    hi_img = r.render(one(high, grey, []), RenderSettings(size=(380, 320), camera=view, lights=lt,
                                                          normals="vertex")).pixels
    lo_img = r.render(panel, RenderSettings(size=(380, 320), camera=view, lights=lt)).pixels
    bare = r.render(one(low, grey, []), RenderSettings(size=(380, 320), camera=view, lights=lt)).pixels
    save("bake_high_vs_low.png", _side_by_side(_label(hi_img, f"high-poly: {len(high.faces)} triangles"),
                                               _label(lo_img, f"low-poly + baked map: {len(low.faces)} triangles"),
                                               _label(bare, f"low-poly alone: {len(low.faces)} triangles")),
         "Making normal maps", "Rendered from a high-poly version, applied to the low-poly: the bolts and grooves "
         "of a panel of many triangles, baked into the normal map of two (middle), shade like the original (left).")
    figures.append(("Making normal maps", "panel_baked_normal.png",
                    f"The baked tangent-space map ({size}x{size}, {baked.report.misses} misses)."))

    say("baking the other maps: AO and curvature from the same rays")
    from .bake import MapSettings

    more = bake_normals(high, low, size=size, extrusion=0.1, max_distance=0.1,
                        maps=MapSettings(maps=("ao", "curvature"), rays=32, ao_distance=0.3))
    ao8 = np.round(np.clip(more.maps["ao"][..., 0], 0, 1) * 255).astype(np.uint8)
    curv8 = np.round(np.clip(0.5 + 0.5 * more.maps["curvature"][..., 0] * 0.1, 0, 1) * 255).astype(np.uint8)
    lit = one(low, Material(name="steel", base_color=grey.base_color, roughness=0.45, normal_texture=TextureRef(0),
                            occlusion_texture=TextureRef(1)),
              [ImageData(b"", "", "baked", encode(more.normals)), ImageData(b"", "", "ao", np.repeat(ao8[..., None],
                                                                                                    3, axis=2))])
    pbr_img = r.render(lit, RenderSettings(size=(380, 320), camera=view, shading="pbr")).pixels

    def square(img8: np.ndarray) -> np.ndarray:
        from PIL import Image

        rgb = np.repeat(img8[..., None], 3, axis=2) if img8.ndim == 2 else img8
        return np.asarray(Image.fromarray(rgb).resize((320, 320), Image.Resampling.LANCZOS))

    save("bake_maps.png", _side_by_side(_label(square(encode(more.normals)), "normals"),
                                        _label(square(ao8), "ambient occlusion (32 rays)"),
                                        _label(square(curv8), "curvature (white convex)"),
                                        _label(pbr_img, "low-poly: normals + AO (PBR)")),
         "Making normal maps", "One bake, several maps (normalkit bake --ao --curvature): the grooves and the rings "
         "round the bolts are occluded, the bolts' domes read convex and the grooves concave; on the right the "
         "two-triangle panel shaded with the normal map and the AO as its occlusion texture.")

    # -------------------------------------------------------------- physically based shading
    say("metallic x roughness, and the rocks under both lighting models")
    axes = "metallic 0 (top row) to 1 (bottom row); roughness 0 (left) to 1 (right)"
    save("pbr_metallic_roughness.png", _label(_pbr_grid(r), axes), "Physically based shading",
         "glTF's metallic-roughness model (--shading pbr): metallic 0 to 1 from top to bottom, roughness 0 to 1 "
         "from left to right, one key light and the built-in studio environment, neutral tone mapping.")
    rocks_phong = shot(sphere, "rocks-sphere", w=360, h=300)
    for mat in sphere.materials:
        mat.metallic, mat.roughness = 0.0, 0.55
    rocks_pbr = shot(sphere, "rocks-sphere", w=360, h=300, shading="pbr", lights=None)
    save("rocks_phong_vs_pbr.png", _side_by_side(_label(rocks_phong, "Blinn-Phong (the lecture's)"),
                                                 _label(rocks_pbr, "PBR: metallic 0, roughness 0.55")),
         "Physically based shading", "The same normal map under both lighting models: the lecture's Blinn-Phong "
         "with one light, and metallic-roughness with the default key light and the studio environment.")

    # -------------------------------------------------------------- contact sheet
    index = out_dir / "index.html"
    sections: dict[str, list[str]] = {}
    for section, f, cap in figures:
        sections.setdefault(section, []).append(
            f'<figure><img src="{html.escape(f)}" loading="lazy"><figcaption>{html.escape(cap)}</figcaption></figure>')
    body = "\n".join(f"<h2>{html.escape(s)}</h2>\n" + "\n".join(items) for s, items in sections.items())
    page = ("<!doctype html><meta charset=utf-8><title>normalkit: normal mapping, the lecture's figures</title>"
            "<style>body{font-family:sans-serif;background:#181818;color:#ddd;margin:24px}figure{display:inline-block;"
            "margin:8px;vertical-align:top;max-width:880px}img{max-width:880px}figcaption{max-width:860px}</style>"
            "<h1>Normal mapping: the lecture's figures</h1>\n" + body + "\n")
    tmp = index.with_name(".index.html.tmp")
    tmp.write_text(page)
    tmp.replace(index)
    r.release()
    say(f"wrote {len(figures)} figures")
    return index
