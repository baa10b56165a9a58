"""How low BC5's angular error can go on a map, beside NVTT and normalkit's encoder: a near-exhaustive search.

    .venv/bin/python benchmarks/bc5_floor.py [--size 256] [--kinds photo,hard] [--keep 16]

For each 4x4 block the search decodes every endpoint pair of each channel whose endpoints lie within two steps of
the block's values (all pairs inside the range included, outliers clipped or not), keeps the ``--keep`` best pairs
of each channel by squared error and the ``--keep`` best by absolute error, and tries every combination of the two
channels' kept pairs for the block's mean angle as a shader sees it (x, y decoded as texture2ddecoder does, z
rebuilt, indices the nearest palette entries). Raising ``--keep`` from 16 to 64 moves the photo map's result by
under 0.01 %: this is the floor of BC5 decoded this way, not of one encoder. It shows whether a goal stated as a
ratio to NVTT's error can be met on a kind of map at all (issue 20: 0.8x on the photo-derived map cannot).

The maps are benchmarks/compress.py's kinds, at a size the search can afford (the statistics of each kind do not
depend on the size: the noise is per texel, the features scale with the map).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from normalkit.maps._bc5 import _angle, _palette

sys.path.insert(0, str(Path(__file__).parent))


@numba.njit(cache=False)
def _decode_channel(t, e0, e1, pal, out):  # pragma: no cover - compiled
    _palette(e0, e1, pal)
    s2 = 0.0
    s1 = 0.0
    for k in range(16):
        best = 1e9
        value = 0
        for i in range(8):
            d = abs(pal[i] - t[k])
            if d < best:
                best = d
                value = pal[i]
        out[k] = value
        s2 += best * best
        s1 += best
    return s2, s1


@numba.njit(parallel=True, cache=False)
def floor_kernel(n, keep, angles):  # pragma: no cover - compiled
    bh, bw = n.shape[0] // 4, n.shape[1] // 4
    for by in numba.prange(bh):
        pal = np.empty(8, np.int64)
        tmp = np.empty(16, np.int64)
        t = np.empty((2, 16))
        for bx in range(bw):
            for k in range(16):
                for c in range(2):
                    t[c, k] = min(255.0, max(0.0, (np.float64(n[4 * by + k // 4, 4 * bx + k % 4, c]) + 1.0) * 127.5))
            cand = np.zeros((2, 2 * keep, 16), np.int64)
            count = np.zeros(2, np.int64)
            for c in range(2):
                lo = t[c].min()
                hi = t[c].max()
                a, b = max(0, int(lo) - 2), min(255, int(hi) + 3)
                m = (b - a + 1) * (b - a + 2) // 2
                e0s = np.empty(m, np.int64)
                e1s = np.empty(m, np.int64)
                s2 = np.empty(m)
                s1 = np.empty(m)
                j = 0
                for e0 in range(a, b + 1):
                    for e1 in range(a, e0 + 1):
                        s2[j], s1[j] = _decode_channel(t[c], e0, e1, pal, tmp)
                        e0s[j], e1s[j] = e0, e1
                        j += 1
                got = 0
                for order in (np.argsort(s2[:j])[:keep], np.argsort(s1[:j])[:keep]):
                    for q in order:
                        _decode_channel(t[c], e0s[q], e1s[q], pal, tmp)
                        cand[c, got] = tmp
                        got += 1
                count[c] = got
            best, bi, bj = 1e30, 0, 0
            for i in range(count[0]):
                for j in range(count[1]):
                    s = 0.0
                    for k in range(16):
                        s += _angle(n, 4 * by + k // 4, 4 * bx + k % 4, cand[0, i, k], cand[1, j, k])
                    if s < best:
                        best, bi, bj = s, i, j
            for k in range(16):
                yy, xx = 4 * by + k // 4, 4 * bx + k % 4
                angles[yy, xx] = _angle(n, yy, xx, cand[0, bi, k], cand[1, bj, k])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--kinds", default="photo,hard")
    ap.add_argument("--keep", type=int, default=16)
    a = ap.parse_args()
    from compress import height_of

    from normalkit.generate import normals_from_height
    from normalkit.io import read_normal_map, write_normal_map
    from normalkit.maps._bc5 import encode_bc5
    from normalkit.maps.compress import angular_error, degrees_summary

    nv = shutil.which("nvcompress")
    print(f"level 0 angular error at {a.size}² (mean / p99, degrees); the floor keeps {a.keep} + {a.keep} pairs")
    with tempfile.TemporaryDirectory() as d:
        for kind in a.kinds.split(","):
            h, k = height_of(kind, a.size)
            src = write_normal_map(Path(d) / f"{kind}.png", normals_from_height(h, strength=k))
            ref = np.ascontiguousarray(read_normal_map(src)[0], np.float32)
            rows = {}
            for quality in ("normal", "best"):
                rows[f"normalkit {quality}"] = degrees_summary(encode_bc5(ref, quality, measure=True)[1])
            angles = np.zeros(ref.shape[:2], np.float32)
            t = time.perf_counter()
            floor_kernel(ref, a.keep, angles)
            rows["floor"] = degrees_summary(angles)
            took = time.perf_counter() - t
            if nv is not None:
                out = Path(d) / "nv.dds"
                subprocess.run([nv, "-bc5", "-normal", "-nomips", str(src), str(out)], check=True,
                               capture_output=True)
                rows["nvcompress"] = angular_error(ref, read_normal_map(out)[0])
            base = rows.get("nvcompress", rows["floor"])[0]
            for name, (mean, p99, _) in rows.items():
                print(f"{kind:<6} {name:<17} {mean:.3f} / {p99:.3f}  ({mean / base:.3f}x NVTT's mean)")
            print(f"{kind:<6} (the floor's search took {took:.1f} s)", flush=True)


if __name__ == "__main__":
    main()
