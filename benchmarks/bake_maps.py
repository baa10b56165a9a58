"""The baker's other maps beside Blender Cycles' AO bake of the same pair, size and ray count, in one run.

    python benchmarks/bake_maps.py [--size 2048] [--rays 64] [--resolution 708] [--repeat 3] [--pair panel|torus]

On the ~1M-triangle bolted panel (normalkit.bake.examples.panel_pair) it prints, as medians of whole processes:
- `normalkit bake` (the normal map alone), with the maps that share its rays (object normals, height,
  curvature, ID: the issue's goal is at most 1.5x the normal map alone), and with `--ao` at --rays;
- Blender 3.4's Cycles `bake(type="AO")`, selected to active, --rays samples, the same AO distance (the bake
  call alone, after Blender's start and import), where `blender` is installed: the ratio Blender / normalkit;
- noise: normalkit's AO against its own 1024-ray bake (the converged answer), Blender's as the RMS difference of
  two bakes with different seeds / sqrt(2) (the standard deviation of its estimate, which needs no reference);
  and the mean difference between normalkit's 1024-ray AO and Blender's (the bias between the two definitions).
Debian's Blender needs python3-numpy (apt) for its glTF importer.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def whole(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--rays", type=int, default=64)
    ap.add_argument("--resolution", type=int, default=708, help="panel grid: 2 * N² high-poly triangles")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--distance", type=float, default=0.3, help="AO distance, scene units (the panel is 2 wide)")
    ap.add_argument("--pair", choices=("panel", "torus"), default="panel",
                    help="the ~1M-triangle panel, or a rippled torus (518k triangles) whose sides occlude each other")
    ap.add_argument("--times-only", action="store_true", help="only normalkit's times (no reference, no peer)")
    args = ap.parse_args()

    from normalkit.bake.examples import panel_pair, torus_pair
    from normalkit.io import read_image, write_gltf
    from normalkit.scene import Instance, Scene
    from normalkit.tangents import compute_tangents

    high, low = panel_pair(resolution=args.resolution) if args.pair == "panel" else torus_pair()
    low, _ = compute_tangents(low)
    reach = ["0.1", "0.1"] if args.pair == "panel" else ["0.05", "0.06"]  # extrusion, max distance
    exe = str(Path(sys.executable).with_name("normalkit"))
    size = str(args.size)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        hp, lp = tmp / "high.glb", tmp / "low.glb"
        write_gltf(hp, Scene(instances=[Instance(high, np.eye(4))]))
        write_gltf(lp, Scene(instances=[Instance(low, np.eye(4))]))
        base = [exe, "bake", "--high", str(hp), "--low", str(lp), "-o", str(tmp / "n.png"), "--size", size,
                "--extrusion", reach[0], "--max-distance", reach[1], "--force"]
        shared = ["--object-normals", str(tmp / "obj.png"), "--height", str(tmp / "h.png"), "--curvature",
                  str(tmp / "c.png"), "--id", str(tmp / "id.png")]
        ao = ["--ao", str(tmp / "ao.exr"), "--ao-rays", str(args.rays), "--ao-distance", str(args.distance)]
        whole(base + shared + ao)  # the numba cache
        times: dict[str, list[float]] = {"normal": [], "shared": [], "ao": []}
        for _ in range(args.repeat):  # interleaved, so a noisy neighbour weighs on all three alike
            times["normal"].append(whole(base))
            times["shared"].append(whole(base + shared))
            times["ao"].append(whole(base + ao))
        t = {k: statistics.median(v) for k, v in times.items()}
        tri = len(high.faces)
        print(f"bake {size}² from {tri} triangles, whole process (median of {args.repeat}):")
        print(f"  normal map alone                        {t['normal']:7.2f} s")
        print(f"  + object normals, height, curvature, ID {t['shared']:7.2f} s  ({t['shared'] / t['normal']:.2f}x "
              "the normal map alone)")
        print(f"  + AO, {args.rays} rays                         {t['ao']:7.2f} s  ({t['ao'] / t['normal']:.2f}x)")
        if args.times_only:
            return 0
        ours = read_image(tmp / "ao.exr").pixels.astype(np.float64)
        ref_cmd = base[:-1] + ["--ao", str(tmp / "ref.exr"), "--ao-rays", "1024", "--ao-distance", str(args.distance),
                               "--force"]
        t_ref = whole(ref_cmd)
        ref = read_image(tmp / "ref.exr").pixels.astype(np.float64)
        noise = float(np.sqrt(np.mean((ours - ref) ** 2)))  # the panel's UVs fill the square
        print(f"  normalkit AO noise (RMS against its 1024-ray bake, {t_ref:.1f} s): {noise:.4f}")
        blender = shutil.which("blender")
        if not blender:
            print("  (blender not installed: no peer)")
            return 0
        peer = Path(__file__).with_name("blender_peer.py")
        runs = []
        for seed in (1, 2):
            out = tmp / f"blender{seed}.exr"
            res = subprocess.run([blender, "-b", "--factory-startup", "--python", str(peer), "--", "ao", str(hp),
                                  str(lp), str(out), size, reach[0], str(float(reach[0]) + float(reach[1])),
                                  str(args.rays), str(args.distance),
                                  str(seed)], capture_output=True, text=True, check=True)
            runs.append((float(res.stdout.split("seconds=")[1].split()[0]),
                         read_image(out).pixels[..., 0].astype(np.float64)))
        t_b = statistics.median(r[0] for r in runs)
        b_noise = float(np.sqrt(np.mean((runs[0][1] - runs[1][1]) ** 2) / 2))
        bias = float(np.mean(runs[0][1] - ref))
        print(f"  Blender Cycles AO bake, {args.rays} samples (call alone): {t_b:.2f} s: {t_b / t['ao']:.2f}x "
              f"normalkit's whole process (normal map + AO); noise (two seeds) {b_noise:.4f}, "
              f"{b_noise / noise:.2f}x normalkit's")
        print(f"  mean difference Blender - normalkit (1024 rays): {bias:+.4f}, mean |difference| "
              f"{np.mean(np.abs(runs[0][1] - ref)):.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
