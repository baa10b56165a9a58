"""Whole-process times of the commands users call once per file, beside their peers, in one run (issue 28).

    .venv/bin/python benchmarks/startup.py [--repeat 15] [--other /path/to/another/normalkit]

Each case runs ours, GEGL's ``gegl:normal-map`` where it is the peer, and ``--other`` (another checkout's
``normalkit`` console script: an earlier commit, to see what a change did) in turn, ``--repeat`` times,
alternating, so that a noisy machine slows all of them alike; medians are printed with their ratio.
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


def _seconds(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t


def _alternate(cases: dict[str, list[str]], repeat: int) -> dict[str, float]:
    for cmd in cases.values():  # warm the file cache and any first-run work
        _seconds(cmd)
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeat):
        for name, cmd in cases.items():
            times[name].append(_seconds(cmd))
    return {name: statistics.median(t) for name, t in times.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--other", help="another normalkit executable to compare with (an earlier commit's venv)")
    args = ap.parse_args()
    ours = str(Path(sys.executable).with_name("normalkit"))
    from normalkit.io import write_image
    from normalkit.textures import value_noise

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for size in (256, 4096):
            h = 0.7 * value_noise(size, max(16, size // 16), 1) + 0.3 * value_noise(size, max(4, size // 64), 2)
            write_image(tmp / f"h{size}.png", np.round(h * 255).astype(np.uint8))
        print(f"medians of {args.repeat} alternating runs (whole processes)")
        for label, words in (("normalkit --version", ["--version"]),):
            cases = {"ours": [ours, *words]}
            if args.other:
                cases["other"] = [args.other, *words]
            _print(label, _alternate(cases, args.repeat))
        for size in (256, 4096):
            src = tmp / f"h{size}.png"
            cases = {"ours": [ours, "generate", str(src), "-o", str(tmp / "ours.png"), "--strength", "4", "--force"]}
            if args.other:
                cases["other"] = [args.other, "generate", str(src), "-o", str(tmp / "other.png"), "--strength", "4",
                                  "--force"]
            gegl = shutil.which("gegl")
            if gegl:
                cases["gegl"] = [gegl, str(src), "--", "gegl:normal-map", "scale=4", "tileable=true", "gegl:png-save",
                                 f"path={tmp / 'gegl.png'}", "bitdepth=8", "compression=1"]
            _print(f"generate {size}² 8-bit PNG -> 8-bit PNG", _alternate(cases, args.repeat if size < 4096 else
                                                                        max(3, args.repeat // 3)))
        subprocess.run(cases["ours"][:1] + ["generate", str(tmp / "h256.png"), "-o", str(tmp / "n256.png")],
                       check=True, capture_output=True)
        cases = {"ours": [ours, "check", str(tmp / "n256.png")]}
        if args.other:
            cases["other"] = [args.other, "check", str(tmp / "n256.png")]
        _print("check 256² 8-bit PNG", _alternate(cases, args.repeat))
    return 0


def _print(label: str, medians: dict[str, float]) -> None:
    ours = medians["ours"]
    others = ", ".join(f"{name} {t:.3f} s ({t / ours:.2f}x ours)" for name, t in medians.items() if name != "ours")
    print(f"{label:<40} ours {ours:.3f} s" + (f"; {others}" if others else ""), flush=True)


if __name__ == "__main__":
    sys.exit(main())
