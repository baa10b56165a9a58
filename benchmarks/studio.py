"""The studio under load: 8 concurrent clients x 200 preview requests (512² maps) against uvicorn on 127.0.0.1,
beside the same requests made one at a time in the same run; latency p50/p99 and the server's memory.

    .venv/bin/python benchmarks/studio.py [--clients 8] [--requests 200]

The load stops by itself (a fixed number of requests, each with a timeout).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import re
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


TOKEN = ""  # the page's token: every /api/ request carries it, as the page's own requests do


def page_token(root: str) -> str:
    with urllib.request.urlopen(root, timeout=30) as r:
        return re.search(r'name="normalkit-token" content="([^"]+)"', r.read().decode()).group(1)


def fetch(url: str) -> float:
    t = time.perf_counter()
    with urllib.request.urlopen(urllib.request.Request(url, headers={"X-Normalkit-Token": TOKEN}), timeout=30) as r:
        r.read()
        assert r.status == 200
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--requests", type=int, default=200)
    a = ap.parse_args()
    port = 8791
    exe = Path(sys.executable).with_name("normalkit")
    proc = subprocess.Popen([str(exe), "studio", "--port", str(port)], stdout=subprocess.PIPE, text=True)
    try:
        proc.stdout.readline()  # "normalkit studio on ..."
        global TOKEN
        TOKEN = page_token(f"http://127.0.0.1:{port}/")
        base = f"http://127.0.0.1:{port}/api/map.png?image=i1&max=512"
        with concurrent.futures.ThreadPoolExecutor(a.clients) as pool:  # warm-up: kernels, threads, allocator
            list(pool.map(fetch, [f"{base}&strength={1 + i % 7}" for i in range(a.clients * 25)]))
        serial = [fetch(f"{base}&strength={1 + i % 13}") for i in range(50)]
        before = rss_mb(proc.pid)
        urls = [f"{base}&strength={1 + (i * 7) % 29}&kernel={'sobel' if i % 2 else 'scharr'}"
                for i in range(a.clients * a.requests)]
        t = time.perf_counter()
        with concurrent.futures.ThreadPoolExecutor(a.clients) as pool:
            times = list(pool.map(fetch, urls))
        wall = time.perf_counter() - t
        after = rss_mb(proc.pid)
        q = statistics.quantiles(times, n=100)
        print(f"one client, one request at a time: p50 {statistics.median(serial) * 1e3:.1f} ms")
        print(f"{a.clients} clients x {a.requests} requests (512² previews): p50 {q[49] * 1e3:.1f} ms, "
              f"p99 {q[98] * 1e3:.1f} ms, {len(times) / wall:.0f} requests/s, 0 errors")
        print(f"server memory: {before:.0f} MB after warm-up, {after:.0f} MB after the load "
              f"({after / before - 1:+.1%})")
    finally:
        proc.terminate()
        proc.wait(timeout=30)


if __name__ == "__main__":
    main()
