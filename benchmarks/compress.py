"""BC5 (and BC1/BC7) of four kinds of normal map, normalkit encode beside NVIDIA Texture Tools 2's nvcompress in the
same run: the angular error a shader sees (x, y decoded by texture2ddecoder, z rebuilt, the angle to the source's
unit normal, level 0) and the whole-process time with the mip chain, at each size.

    .venv/bin/python benchmarks/compress.py [--sizes 2048,4096] [--repeat 3] [--kinds smooth,photo,hard,flat]

The four kinds: a smooth relief (low-frequency value noise), a photo-derived map (a sine relief plus fine noise,
as a photo's luminance gives), a baked hard-surface map (bevelled panels and rivets: flat faces, sharp edges) and
a map with large flat regions (a few features on flat ground). nvcompress is run as ``-bc5 -normal`` (its best
quality in NVTT 2: the default, not -fast), with its mips; both encoders are given the same 8-bit PNG.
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


def timed(cmd: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def height_of(kind: str, size: int) -> tuple[np.ndarray, float]:
    """(height in [0, 1], strength) of one kind of map."""
    from normalkit.textures import value_noise

    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:size, 0:size] / size
    if kind == "smooth":
        return value_noise(size, 32, 5), size / 128
    if kind == "photo":  # a sine relief plus fine noise
        relief = 0.25 * np.sin(2 * np.pi * 6 * x) * np.sin(2 * np.pi * 4 * y)
        h = 0.5 + relief + 0.08 * rng.standard_normal((size, size))
        return np.clip(h, 0, 1), 4.0
    if kind == "hard":  # bevelled panels with rivets: flat faces, 45-degree bevels, sharp edges
        cells = 8
        u, v = (x * cells) % 1.0, (y * cells) % 1.0
        edge = np.minimum(np.minimum(u, 1 - u), np.minimum(v, 1 - v))
        h = np.clip(edge / 0.06, 0, 1) * 0.5
        ru, rv = (x * cells * 4) % 1.0 - 0.5, (y * cells * 4) % 1.0 - 0.5
        rivet = np.sqrt(np.clip(0.02 - ru * ru - rv * rv, 0, None)) * 3
        return np.clip(h + np.where(edge > 0.1, rivet, 0), 0, 1), size / 256 * 6
    if kind == "flat":  # a few round features on flat ground
        h = np.zeros((size, size))
        for cx, cy, r in rng.uniform([0, 0, 0.03], [1, 1, 0.08], (12, 3)):
            h += np.sqrt(np.clip(r * r - (x - cx) ** 2 - (y - cy) ** 2, 0, None)) / r
        return np.clip(h, 0, 1), size / 128
    raise SystemExit(f"--kinds: unknown kind {kind!r}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="2048,4096")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--kinds", default="smooth,photo,hard,flat")
    ap.add_argument("--formats", default="bc5", help="bc5, and bc1/bc7 to report their error beside NVTT's")
    a = ap.parse_args()
    from normalkit.generate import normals_from_height
    from normalkit.io import read_normal_map, write_normal_map
    from normalkit.maps.compress import angular_error

    exe = str(Path(sys.executable).with_name("normalkit"))
    nv = shutil.which("nvcompress")
    tmp = Path(tempfile.mkdtemp(prefix="nk-bc5-"))
    nv_flag = {"bc5": "-bc5", "bc1": "-bc1", "bc7": None}
    print(f"level 0 angular error (mean / p99, degrees) and whole-process time with mips, median of {a.repeat}")
    try:
        for size in (int(s) for s in a.sizes.split(",")):
            for kind in a.kinds.split(","):
                h, k = height_of(kind, size)
                src = write_normal_map(tmp / f"{kind}_{size}.png", normals_from_height(h, strength=k))
                ref, _ = read_normal_map(src)  # what both encoders are given: the 8-bit map, as unit vectors
                for fmt in a.formats.split(","):
                    ours = tmp / "ours.dds"
                    t_ours = timed([exe, "encode", str(src), "-o", str(ours), "--format", fmt, "--mips", "--force"],
                                   a.repeat)
                    e_ours = angular_error(ref, read_normal_map(ours)[0])
                    line = (f"{size}² {kind:<6} {fmt}: normalkit {e_ours[0]:.3f} / {e_ours[1]:.3f} in "
                            f"{t_ours:5.2f} s")
                    if nv is not None and nv_flag[fmt] is not None:
                        theirs = tmp / "nv.dds"
                        t_nv = timed([nv, nv_flag[fmt], "-normal", str(src), str(theirs)], a.repeat)
                        e_nv = angular_error(ref, read_normal_map(theirs)[0])
                        line += (f"; nvcompress {e_nv[0]:.3f} / {e_nv[1]:.3f} in {t_nv:5.2f} s; mean "
                                 f"{e_ours[0] / e_nv[0]:.2f}x, p99 {e_ours[1] / e_nv[1]:.2f}x, time "
                                 f"{t_ours / t_nv:.2f}x")
                    elif nv is None:
                        line += "; nvcompress not installed (apt-get install libnvtt-bin)"
                    print(line, flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
