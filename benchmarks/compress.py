"""A 4096² normal map to BC5 DDS with its mip chain: normalkit encode beside NVIDIA Texture Tools 2's nvcompress
(-fast and default) on the same map in the same run: whole-command time and the angular error of level 0
(decoded by normalkit's reader in both cases, against the float map).

    .venv/bin/python benchmarks/compress.py [--size 4096] [--repeat 3]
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


def timed(cmd: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    from normalkit.generate import normals_from_height
    from normalkit.io import read_normal_map, write_normal_map
    from normalkit.maps.compress import angular_error
    from normalkit.textures import value_noise

    tmp = Path(tempfile.mkdtemp(prefix="nk-bc5-"))
    try:
        n = normals_from_height(value_noise(a.size, 32, 5), strength=a.size / 128)
        src = write_normal_map(tmp / "n.png", n)
        ref, _ = read_normal_map(src)  # what both encoders are given: the 8-bit map
        exe = str(Path(sys.executable).with_name("normalkit"))
        ours = timed([exe, "encode", str(src), "-o", str(tmp / "ours.dds"), "--format", "bc5", "--mips", "--force"],
                     a.repeat)
        e_ours = angular_error(ref, read_normal_map(tmp / "ours.dds")[0])
        print(f"{a.size}² normal map -> BC5 DDS with mips, whole command, median of {a.repeat}:")
        print(f"  normalkit encode          {ours:6.2f} s   level 0 error mean {e_ours[0]:.3f} deg, p99 "
              f"{e_ours[1]:.3f}")
        if shutil.which("nvcompress") is None:
            print("  nvcompress: not installed (apt-get install libnvtt-bin)")
            return
        for label, extra in (("nvcompress -fast", ["-fast"]), ("nvcompress (default)", [])):
            out = tmp / "nv.dds"
            t = timed(["nvcompress", "-bc5", "-normal", *extra, str(src), str(out)], a.repeat)
            e = angular_error(ref, read_normal_map(out)[0])
            print(f"  {label:<25} {t:6.2f} s   level 0 error mean {e[0]:.3f} deg, p99 {e[1]:.3f}   "
                  f"(ours {t / ours:.2f}x faster)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
