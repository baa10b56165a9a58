"""Batch throughput: the local executor, a 2-worker Dask cluster on 127.0.0.1 and GEGL under xargs -P2, on the
same textures in the same run; and the scheduler's cost per task (a no-op group through the same path).

    .venv/bin/python benchmarks/batch.py [--count 200] [--size 2048] [--repeat 3]

Files per second are medians of --repeat runs of the whole command (start-up included). docs/scaling.md uses
the per-task cost to estimate what a million textures on 100 workers would take.
"""

from __future__ import annotations

import argparse
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BIN = Path(sys.executable).parent


def make_textures(folder: Path, count: int, size: int) -> list[Path]:
    from normalkit.io import write_image
    from normalkit.textures import value_noise

    folder.mkdir(parents=True, exist_ok=True)
    base = value_noise(size, 16, 1)
    paths = []
    for i in range(count):  # distinct content per file, cheap to make: rolled copies of one noise field
        h = np.roll(base, (17 * i, 31 * i), axis=(0, 1))
        paths.append(write_image(folder / f"t{i:04d}.png", np.round(h * 255).astype(np.uint8), overwrite=True))
    return paths


def timed(cmd: list[str], out: Path, repeat: int, env=None) -> float:
    times = []
    for _ in range(repeat):
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)
        t = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def start_cluster(folder: Path, workers: int):
    sched = folder / "scheduler.json"
    dask = [str(BIN / "dask")]
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    while not sched.exists():
        time.sleep(0.1)
    for i in range(workers):
        procs.append(subprocess.Popen([*dask, "worker", "--scheduler-file", str(sched), "--nthreads", "1",
                                       "--no-dashboard", "--local-directory", str(folder / f"w{i}")],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    from distributed import Client

    client = Client(scheduler_file=str(sched))
    client.wait_for_workers(workers, timeout=120)
    return procs, client


def per_task_cost(client, n: int = 2000) -> float:
    """Seconds per task of the batch path itself: run_group on empty groups, through client.map/as_completed."""
    from distributed import as_completed

    from normalkit.batch import run_group

    client.gather(client.map(run_group, [[]] * 50, [1] * 50, pure=False))  # warm-up
    t = time.perf_counter()
    futures = client.map(run_group, [[] for _ in range(n)], [1] * n, pure=False)
    for _ in as_completed(futures):
        pass
    return (time.perf_counter() - t) / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="nk-batch-"))
    try:
        make_textures(tmp / "in", a.count, a.size)
        pattern = str(tmp / "in" / "*.png")
        nk = [str(BIN / "normalkit"), "generate", pattern, "--strength", "8"]
        local = timed([*nk, "-o", str(tmp / "local")], tmp / "local", a.repeat)
        procs, client = start_cluster(tmp, 2)
        try:
            address = client.scheduler.address
            dask = timed([*nk, "-o", str(tmp / "dask"), "--scheduler", address], tmp / "dask", a.repeat)
            cost = per_task_cost(client)
        finally:
            client.close()
            for p in procs[::-1]:
                p.send_signal(signal.SIGINT)
            for p in procs:
                p.wait(timeout=30)
        print(f"{a.count} textures of {a.size}², generate -> 8-bit PNG, whole command, median of {a.repeat}:")
        print(f"  local executor (2 processes)      {a.count / local:7.2f} files/s  ({local:.2f} s)")
        print(f"  Dask, 2 workers on 127.0.0.1      {a.count / dask:7.2f} files/s  ({dask:.2f} s; "
              f"{dask / local - 1:+.1%} vs local)")
        gegl = shutil.which("gegl")
        if gegl:
            script = (f'gegl "$1" -- gegl:normal-map scale=8 tileable=true gegl:png-save '
                      f'path="{tmp}/gegl/$(basename "$1")" bitdepth=8 compression=1')
            cmd = ["sh", "-c", f"ls {tmp}/in/*.png | xargs -P2 -n1 sh -c '{script}' sh"]
            g = timed(cmd, tmp / "gegl", a.repeat)
            print(f"  GEGL gegl:normal-map, xargs -P2   {a.count / g:7.2f} files/s  ({g:.2f} s); "
                  f"local is {g / local:.2f}x, Dask {g / dask:.2f}x GEGL's rate")
        else:
            print("  GEGL: not installed (apt-get install gegl)")
        print(f"scheduler cost per task (empty run_group through client.map + as_completed): {cost * 1e3:.2f} ms")
        print(f"  one generate job here: {local / a.count * 2 * 1e3:.0f} ms of a worker's time -> "
              f"{cost / (local / a.count * 2):.2%} of it")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
