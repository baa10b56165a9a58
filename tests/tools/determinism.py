"""Hashes of generate's outputs for fixed inputs: the same on every CPU, or the test fails.

Run as ``python tests/tools/determinism.py OUTDIR`` (prints one JSON object: case -> sha256). The inputs
are built from integers only (PCG64 integers, integer box sums), so no libm or SIMD-dispatched NumPy
function can make the *input* differ between machines; any difference is in normalkit's own arithmetic.
``tests/test_determinism.py`` runs this under several numba CPU targets (``NUMBA_CPU_NAME``) and compares
with the hashes committed in ``tests/fixtures/determinism.json``.
"""

from __future__ import annotations

import hashlib
import io
import json
import sys
from pathlib import Path

import numpy as np


def inputs() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(20261215)
    noise = rng.integers(0, 256, (96, 80), dtype=np.int64)
    c = np.cumsum(np.cumsum(np.pad(noise, ((1, 0), (1, 0))), 0), 1)  # 5x5 box sums, in integers
    box = (c[5:, 5:] - c[:-5, 5:] - c[5:, :-5] + c[:-5, :-5]) // 25
    grey8 = box.astype(np.uint8)
    grey16 = (box * 257 + rng.integers(0, 257, box.shape)).astype(np.uint16)
    rgb8 = np.stack([grey8, np.roll(grey8, 7, 0), np.roll(grey8, 11, 1)], -1)
    return {"grey8": grey8, "grey16": grey16, "rgb8": rgb8}


def cases():
    """(name, input, height options, normal options)."""
    out = []
    for kernel in ("central", "sobel", "sobel5", "scharr", "prewitt"):
        for bits in (None, 8, 16):
            out.append((f"{kernel}-bits{bits}", "grey8", {}, {"kernel": kernel, "strength": 8.0, "bits": bits}))
    out += [
        ("clamp-16", "grey16", {}, {"edges": "clamp", "strength": 12.0, "bits": 16}),
        ("minz-float", "grey8", {}, {"min_z": 0.6, "strength": 40.0, "bits": None}),
        ("medium-float", "grey8", {}, {"scales": "medium", "strength": 8.0, "bits": None}),
        ("scales-16", "grey16", {}, {"scales": (1.0, 0.5, 0.25), "strength": 8.0, "bits": 16}),
        ("dither-8", "grey8", {}, {"dither": True, "strength": 8.0, "bits": 8}),
        ("directx-8", "grey8", {}, {"y": "directx", "strength": 8.0, "bits": 8}),
        ("lum-blur-float", "rgb8", {"source": "luminance", "blur": 1.5}, {"strength": 8.0, "bits": None}),
        ("avg-invert-16", "rgb8", {"source": "average", "invert": True}, {"strength": 8.0, "bits": 16}),
        ("dequant-float", "grey8", {"dequantize": True}, {"strength": 8.0, "bits": None}),
    ]
    return out


def run(out_dir: Path) -> dict[str, str]:
    from normalkit.cli import main
    from normalkit.generate import height_from_image, normals_from_height
    from normalkit.io import write_image

    data = inputs()
    hashes = {}
    for name, src, hopts, nopts in cases():
        a = data[src]
        h = height_from_image(a, **hopts) if hopts else a
        n = normals_from_height(h, **nopts)
        hashes[name] = hashlib.sha256(np.ascontiguousarray(n).tobytes()).hexdigest()
    # block compression (the encoder's own code, and the 8-bit texels it starts from)
    from normalkit.maps.compress import compress

    n = normals_from_height(data["grey8"], strength=8.0)
    for fmt in ("bc5", "bc7", "rgba8"):
        levels, _ = compress(n, fmt, mips=True, measure="none", y="directx" if fmt == "rgba8" else "opengl")
        hashes[f"encode-{fmt}"] = hashlib.sha256(b"".join(lv.data for lv in levels)).hexdigest()
    # whole files through the CLI, as a user gets them
    src = write_image(out_dir / "in.png", data["rgb8"], overwrite=True)
    for suffix, extra in ((".png", []), (".png", ["--bits", "16"]), (".exr", []), (".npy", [])):
        dst = out_dir / f"out{len(hashes)}{suffix}"
        code = main(["generate", str(src), "-o", str(dst), "--strength", "8", "--blur", "1", "--force", *extra],
                    stdout=io.StringIO())  # stdout is this tool's JSON
        assert code == 0
        hashes[f"cli{suffix}{''.join(extra)}"] = hashlib.sha256(dst.read_bytes()).hexdigest()
    return hashes


if __name__ == "__main__":
    print(json.dumps(run(Path(sys.argv[1])), indent=1, sort_keys=True))
