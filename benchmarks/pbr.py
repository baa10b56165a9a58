"""PBR frame time: normalkit's PBR path (with image-based light) beside its Blinn-Phong frame and pygfx.

    .venv/bin/python benchmarks/pbr.py [--size 1024] [--frames 15] [--no-pygfx]

One scene for all: a UV sphere of 100,352 triangles with a 1024² base-colour texture and a 1024² normal
map, one directional light, 1024 x 1024 pixels, read back to NumPy. Frames alternate between the
renderers (one of each per round) so that a noisy machine slows all of them alike; medians are printed
with the ratios. normalkit: moderngl on EGL (llvmpipe here), 4x MSAA as `normalkit render` uses, and
1 sample; the stages of its frame from ``Renderer.timings``. Peer: pygfx 0.17 (wgpu on Vulkan: lavapipe
here), MeshStandardMaterial with the same mesh, textures and light, pixel_scale 1, read back with
``canvas.draw()``. pygfx is not a dependency of normalkit: ``pip install pygfx==0.17.0`` and, on Debian,
``apt-get install mesa-vulkan-drivers`` for lavapipe.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from normalkit.codec import encode
from normalkit.generate import normals_from_height
from normalkit.mesh import uv_sphere
from normalkit.scene import ImageData, Instance, Material, Scene, TextureRef
from normalkit.tangents import compute_tangents
from normalkit.textures import value_noise

try:
    from normalkit.scene import Light
except ImportError:  # normalkit before 2026-12-15 (for a before/after run of the Phong frame)
    from normalkit.render import Light

LIGHT = (-0.5, 0.6, 0.8)


def content(tex: int):
    height = value_noise(tex, 32, 3)
    normal = encode(normals_from_height(height, strength=6.0), bits=8)
    albedo = np.round(np.stack([0.55 + 0.35 * height, 0.45 + 0.3 * height, 0.35 + 0.2 * height], -1) * 255)
    mesh, _ = compute_tangents(uv_sphere(224, 224))
    return mesh, albedo.astype(np.uint8), normal


def ours_scene(mesh, albedo, normal) -> Scene:
    mat = Material(base_color_texture=TextureRef(0), normal_texture=TextureRef(1), metallic=0.2, roughness=0.5)
    return Scene(instances=[Instance(mesh.with_(material=0), np.eye(4))], materials=[mat],
                 images=[ImageData(b"", "image/png", "albedo", albedo), ImageData(b"", "image/png", "normal", normal)])


def pygfx_frame(mesh, albedo, normal, size: int):
    import pygfx as gfx
    from rendercanvas.offscreen import RenderCanvas

    canvas = RenderCanvas(size=(size, size), pixel_ratio=1)
    renderer = gfx.renderers.WgpuRenderer(canvas, pixel_scale=1)
    geometry = gfx.Geometry(positions=mesh.positions, normals=mesh.normals, texcoords=mesh.uvs[0],
                            indices=mesh.faces.astype(np.uint32))
    material = gfx.MeshStandardMaterial(map=gfx.Texture(albedo, dim=2, colorspace="srgb"),
                                        normal_map=gfx.Texture(normal, dim=2, colorspace="physical"),
                                        roughness=0.5, metalness=0.2)
    scene = gfx.Scene()
    scene.add(gfx.Mesh(geometry, material))
    light = gfx.DirectionalLight(intensity=2.0)
    light.local.position = LIGHT
    scene.add(light)
    camera = gfx.PerspectiveCamera(40, 1)
    camera.local.position = (0.0, 1.1, 4.0)
    camera.look_at((0.0, 0.0, 0.0))
    canvas.request_draw(lambda: renderer.render(scene, camera))

    def frame():
        return np.asarray(canvas.draw())

    return frame


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--no-pygfx", action="store_true")
    a = ap.parse_args()
    from normalkit.render import Camera, Renderer, RenderSettings

    mesh, albedo, normal = content(1024)
    scene = ours_scene(mesh, albedo, normal)
    r = Renderer()
    cam = Camera(eye=(0.0, 1.1, 4.0))
    light = [Light(vector=LIGHT, intensity=2.0)]
    configs = {
        "pbr+ibl msaa4": RenderSettings(size=(a.size, a.size), camera=cam, shading="pbr", lights=light),
        "phong msaa4": RenderSettings(size=(a.size, a.size), camera=cam, shading="phong", lights=light),
        "pbr+ibl 1 sample": RenderSettings(size=(a.size, a.size), camera=cam, shading="pbr", lights=light,
                                           samples=1),
        "phong 1 sample": RenderSettings(size=(a.size, a.size), camera=cam, shading="phong", lights=light,
                                         samples=1),
    }
    runs = {name: (lambda s=s: r.render(scene, s)) for name, s in configs.items()}
    if not a.no_pygfx:
        try:
            runs["pygfx 0.17"] = pygfx_frame(mesh, albedo, normal, a.size)
        except ImportError as exc:
            print(f"pygfx not measured ({exc}): pip install pygfx==0.17.0; apt-get install mesa-vulkan-drivers")
    times: dict[str, list[float]] = {k: [] for k in runs}
    stages: dict[str, list[dict[str, float]]] = {k: [] for k in configs}
    for fn in runs.values():  # warm-up: programs, uploads, the environment's prefiltering
        fn()
    for _ in range(a.frames):
        for name, fn in runs.items():
            t = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t)
            if name in configs:
                stages[name].append(dict(r.timings))
    print(f"{a.size}x{a.size}, {len(mesh.faces)} triangles, {a.frames} frames each, median ms "
          f"({r.info})")
    med = {k: statistics.median(v) * 1000 for k, v in times.items()}
    for name, ms in med.items():
        extra = ""
        if name in stages:
            parts = {k: statistics.median(st[k] for st in stages[name]) * 1000 for k in stages[name][0]}
            extra = "  (" + ", ".join(f"{k} {v:.1f}" for k, v in parts.items()) + ")"
        print(f"  {name:18s} {ms:7.1f} ms{extra}")
    print(f"  pbr+ibl / phong (msaa4): {med['pbr+ibl msaa4'] / med['phong msaa4']:.2f}x (goal <= 1.5x)")
    if "pygfx 0.17" in med:
        print(f"  pygfx / pbr+ibl (msaa4): {med['pygfx 0.17'] / med['pbr+ibl msaa4']:.2f}x faster (goal >= 2x); "
              f"1 sample: {med['pygfx 0.17'] / med['pbr+ibl 1 sample']:.2f}x")


if __name__ == "__main__":
    main()
