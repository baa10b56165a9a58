"""What `render --specular-aa` does to aliasing: the shimmer of a turning, finely normal-mapped sphere and its
error against a 16x supersampled reference, with the option off and on, in one run.

    .venv/bin/python benchmarks/specular_aa.py [--size 96] [--frames 24] [--uv-scales 3,6,12]

The scene: a UV sphere (96 x 192 quads) filling a --size² frame, a smooth white metal (roughness 0.15) with a
1024² normal map of value noise (strength 6) repeated --uv-scales times around it, the studio environment and one
directional light of pi lux, neutral tone mapping, normalkit's default 4x MSAA. The sphere turns 0.5 degrees
a frame about its axis. For every frame, the reference is the same frame drawn at 4x the size (16 shading
samples a pixel), its linear radiance averaged over each 4 x 4 block, then tone mapped.

- shimmer: the mean |frame k+1 - frame k| over the covered pixels (0..1 sRGB): the flicker a viewer sees,
  beside the reference's own (the texture moves, so it is not zero); the closer to the reference, the better;
- flicker of the error: the mean |(frame k+1 - reference k+1) - (frame k - reference k)|: what changes from
  frame to frame that the reference does not do (aliasing proper);
- error: the mean and 99th percentile of |frame - reference| over the covered pixels and frames.

Medians are not needed: these are image statistics, not times, and the same on every run.
"""

from __future__ import annotations

import argparse

import numpy as np

from normalkit.codec import encode
from normalkit.generate import normals_from_height
from normalkit.mesh import uv_sphere
from normalkit.pbr import tonemap_neutral
from normalkit.render import Camera, Light, Renderer, RenderSettings
from normalkit.scene import ImageData, Instance, Material, Scene, TextureRef
from normalkit.shading import linear_to_srgb
from normalkit.tangents import compute_tangents
from normalkit.textures import value_noise


def scene(mesh, normal, uv: float, angle: float) -> Scene:
    c, s = np.cos(angle), np.sin(angle)
    world = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])
    mat = Material(base_color=(0.95, 0.95, 0.95, 1.0), metallic=1.0, roughness=0.15,
                   normal_texture=TextureRef(0, uv_scale=(uv, uv / 2)))
    return Scene(instances=[Instance(mesh.with_(material=0), world)], materials=[mat],
                 images=[ImageData(b"", "image/png", "normal", normal)])


def frame(renderer: Renderer, sc: Scene, size: int, factor: int, aa: bool) -> tuple[np.ndarray, np.ndarray]:
    """The sRGB picture (0..1) of a frame drawn at size * factor and averaged down to size, and its coverage."""
    s = RenderSettings(size=(size * factor, size * factor), shading="pbr", output="linear", specular_aa=aa,
                       camera=Camera(eye=(0.0, 0.0, 2.9), target=(0.0, 0.0, 0.0), fov=40.0),
                       lights=[Light(kind="directional", vector=(-0.5, 0.6, 0.8), intensity=float(np.pi))])
    px = renderer.render(sc, s).pixels.astype(np.float64)
    px = px.reshape(size, factor, size, factor, 4).mean(axis=(1, 3))
    return linear_to_srgb(np.clip(tonemap_neutral(px[..., :3]), 0, 1)), px[..., 3] > 0.999


def run(size: int, frames: int, uv_scales: list[float]) -> None:
    normal = encode(normals_from_height(value_noise(1024, 64, 3), strength=6.0), bits=8)
    mesh, _ = compute_tangents(uv_sphere(96, 192))
    renderer = Renderer()
    print(f"sphere at {size}², {frames} frames, 0.5 degrees apart; error against the 16x supersampled reference")
    print("| UV scale | shimmer: off | on | reference | flicker of the error: off | on | error mean: off | on | "
          "p99: off | on |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for uv in uv_scales:
        pics: dict[str, list[np.ndarray]] = {"off": [], "on": [], "ref": []}
        cover = None
        for k in range(frames):
            sc = scene(mesh, normal, uv, np.radians(0.5 * k))
            ref, c0 = frame(renderer, sc, size, 4, False)
            off, c1 = frame(renderer, sc, size, 1, False)
            on, c2 = frame(renderer, sc, size, 1, True)
            c = c0 & c1 & c2
            cover = c if cover is None else cover & c
            pics["ref"].append(ref)
            pics["off"].append(off)
            pics["on"].append(on)
        assert cover is not None and cover.sum() > 0.3 * size * size
        shimmer = {k: float(np.mean([np.abs(b - a)[cover].mean() for a, b in zip(v, v[1:], strict=False)]))
                   for k, v in pics.items()}
        flicker = {k: float(np.mean([np.abs((b - rb) - (a - ra))[cover].mean() for a, b, ra, rb in
                                     zip(v, v[1:], pics["ref"], pics["ref"][1:], strict=False)])) for k in ("off", "on")
                   for v in [pics[k]]}
        err = {k: np.concatenate([np.abs(p - r)[cover].ravel() for p, r in zip(pics[k], pics["ref"], strict=True)])
               for k in ("off", "on")}
        print(f"| {uv:g} x {uv / 2:g} | {shimmer['off']:.4f} | {shimmer['on']:.4f} | {shimmer['ref']:.4f} | "
              f"{flicker['off']:.4f} | {flicker['on']:.4f} | "
              f"{err['off'].mean():.4f} | {err['on'].mean():.4f} | {np.percentile(err['off'], 99):.3f} | "
              f"{np.percentile(err['on'], 99):.3f} |")
    renderer.release()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--uv-scales", default="3,6,12")
    a = ap.parse_args()
    run(a.size, a.frames, [float(x) for x in a.uv_scales.split(",")])


if __name__ == "__main__":
    main()
