"""Batches on a real Dask cluster: a `dask scheduler` and two `dask worker` processes on 127.0.0.1 (real TCP),
outputs compared byte for byte with a local run, a worker killed mid-batch, resume, and bad manifests."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from normalkit.io import write_image

from .conftest import periodic_height
from .test_cli import run

pytest.importorskip("distributed")
LEDGER = ".normalkit-ledger.jsonl"


def _dask(*args):
    exe = Path(sys.executable).with_name("dask")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dask"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A scheduler and two single-threaded workers, each its own process; yields (address, client)."""
    from distributed import Client

    folder = tmp_path_factory.mktemp("cluster")
    sched_file = folder / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([*_dask(), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], cwd=folder, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    deadline = time.time() + 60
    while not sched_file.exists() and time.time() < deadline:
        time.sleep(0.1)
    for i in range(2):
        procs.append(subprocess.Popen([*_dask(), "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                                       "--no-dashboard", "--name", f"w{i}", "--local-directory", str(folder / f"w{i}")],
                                      cwd=folder, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    client = Client(scheduler_file=str(sched_file), timeout="30s")
    client.wait_for_workers(2, timeout=120)
    address = client.scheduler.address
    try:
        yield address, client
    finally:
        client.close()
        for p in procs[::-1]:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def _textures(folder: Path, n: int, size: int = 64) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i in range(n):
        out.append(write_image(folder / f"t{i:03d}.png",
                               np.round(periodic_height(size, seed=i) * 255).astype(np.uint8), overwrite=True))
    return out


def _ledger(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / LEDGER).read_text().splitlines()]


def _bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if not p.name.startswith(".")}


def test_generate_batch_on_the_cluster_equals_the_local_run(tmp_path, cluster):
    address, _ = cluster
    src = _textures(tmp_path / "in", 8)
    opts = ["--strength", "6", "--kernel", "scharr", "--bits", "16", "--detail", "fine"]
    code, _, err = run("generate", *map(str, src), "-o", str(tmp_path / "local"), *opts)
    assert code == 0, err
    code, _, err = run("generate", *map(str, src), "-o", str(tmp_path / "dask"), *opts, "--scheduler", address)
    assert code == 0, err
    assert "Dask cluster at" in err
    local, remote = _bytes(tmp_path / "local"), _bytes(tmp_path / "dask")
    assert len(local) == 8 and local == remote
    assert sorted(r["status"] for r in _ledger(tmp_path / "dask")) == ["done"] * 8


def test_bake_manifest_on_the_cluster_equals_the_local_run(tmp_path, cluster):
    from normalkit.bake.examples import bumpy_sphere_pair
    from normalkit.io import write_gltf
    from normalkit.scene import Instance, Scene
    from normalkit.tangents import compute_tangents

    address, _ = cluster
    rows = []
    for i in range(2):
        high, low = bumpy_sphere_pair(subdivisions=4, seed=i) if "seed" in bumpy_sphere_pair.__code__.co_varnames \
            else bumpy_sphere_pair(subdivisions=4)
        low, _ = compute_tangents(low)
        write_gltf(tmp_path / f"high{i}.glb", Scene(instances=[Instance(high, np.eye(4))]))
        write_gltf(tmp_path / f"low{i}.glb", Scene(instances=[Instance(low, np.eye(4))]))
        rows.append({"command": "bake", "high": str(tmp_path / f"high{i}.glb"), "low": str(tmp_path / f"low{i}.glb"),
                     "size": "64", "extrusion": "0.1", "max_distance": "0.2"})
    for where in ("local", "dask"):
        manifest = tmp_path / f"{where}.csv"
        with open(manifest, "w", newline="") as fh:
            w = csv.DictWriter(fh, ["command", "high", "low", "output", "size", "extrusion", "max_distance"])
            w.writeheader()
            for i, r in enumerate(rows):
                w.writerow({**r, "output": str(tmp_path / where / f"bake{i}.png")})
        extra = ["--scheduler", address] if where == "dask" else []
        code, _, err = run("batch", str(manifest), *extra)
        assert code == 0, err
    assert _bytes(tmp_path / "local") == _bytes(tmp_path / "dask") and len(_bytes(tmp_path / "local")) == 2


def test_a_worker_killed_mid_batch_is_survived(tmp_path, cluster):
    address, client = cluster
    src = _textures(tmp_path / "in", 24, size=512)
    out = tmp_path / "out"
    opts = ["--detail", "all", "--blur", "2", "--dequantize"]  # slow enough to kill a worker in the middle
    result = {}

    def go():
        result["run"] = run("generate", *map(str, src), "-o", str(out), *opts, "--scheduler", address,
                            "--retries", "2")

    t = threading.Thread(target=go)
    t.start()
    deadline = time.time() + 120
    while time.time() < deadline and not ((out / LEDGER).exists() and len(_ledger(out)) >= 3):
        time.sleep(0.05)
    pids = client.run(os.getpid)  # worker address -> pid
    busy = [a for a, keys in client.processing().items() if keys] or list(pids)
    os.kill(pids[busy[0]], signal.SIGKILL)  # the worker process itself (its nanny starts another)
    t.join(timeout=300)
    code, _, err = result["run"]
    assert code == 0, err
    names = [p.name for p in out.iterdir()]
    assert sorted(n for n in names if not n.startswith(".")) == sorted(f"{p.stem}_normal.png" for p in src)
    assert [n for n in names if n.startswith(".") and n != LEDGER] == []  # no temporary file left
    keys = [r["key"] for r in _ledger(out)]
    assert len(keys) == len(set(keys)) == 24  # every job once
    client.wait_for_workers(2, timeout=120)


def test_resume_does_only_what_is_left_and_what_changed(tmp_path):
    src = _textures(tmp_path / "in", 6)
    out = tmp_path / "out"
    assert run("generate", *map(str, src[:4]), "-o", str(out))[0] == 0  # a batch stopped after 4 of 6
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.suffix == ".png"}
    code, _, err = run("generate", *map(str, src), "-o", str(out), "--resume")
    assert code == 0 and "2 job(s)" in err and "4 already done" in err, err
    assert all((out / n).stat().st_mtime_ns == m for n, m in before.items())
    write_image(src[1], np.round(periodic_height(64, seed=99) * 255).astype(np.uint8), overwrite=True)
    code, _, err = run("generate", *map(str, src), "-o", str(out), "--resume")
    assert code == 0 and "1 job(s)" in err and "5 already done" in err, err
    assert (out / "t000_normal.png").stat().st_mtime_ns == before["t000_normal.png"]
    assert (out / "t001_normal.png").stat().st_mtime_ns != before["t001_normal.png"]
    touched = src[2]
    os.utime(touched)  # touched, not changed: its content hash says it is the same
    code, _, err = run("generate", *map(str, src), "-o", str(out), "--resume")
    assert code == 0 and "0 job(s)" in err


def test_a_manifest_with_a_bad_row_is_refused_whole(tmp_path):
    src = _textures(tmp_path / "in", 2)
    manifest = tmp_path / "jobs.csv"
    manifest.write_text("command,input,output,strength\n"
                        f"generate,{src[0]},{tmp_path / 'o' / 'a.png'},4\n"
                        f"generate,{src[1]},{tmp_path / 'o' / 'b.png'},strong\n")
    code, _, err = run("batch", str(manifest))
    assert code == 2 and "row 3: strength: " in err and not (tmp_path / "o").exists()  # the column's name
    manifest.write_text("command,input,output,strenght\n" f"generate,{src[0]},{tmp_path / 'o' / 'a.png'},4\n")
    code, _, err = run("batch", str(manifest))
    assert code == 2 and "row 2" in err and "strenght" in err
    jsonl = tmp_path / "jobs.jsonl"
    jsonl.write_text(json.dumps({"command": "mips", "input": str(src[0]), "output": "x/"}) + "\n")  # no batch op
    code, _, err = run("batch", str(jsonl))
    assert code == 2 and "row 1" in err and "command" in err


def test_a_missing_input_fails_that_job_only(tmp_path):
    src = _textures(tmp_path / "in", 2)
    manifest = tmp_path / "jobs.jsonl"
    lines = [{"command": "generate", "input": str(src[0]), "output": str(tmp_path / "o" / "a.png"), "strength": 4},
             {"command": "generate", "input": str(tmp_path / "gone.png"), "output": str(tmp_path / "o" / "b.png")},
             {"command": "check", "input": str(src[1]), "output": str(tmp_path / "o" / "c.json")},
             {"command": "convert", "input": str(src[1]), "output": str(tmp_path / "o" / "d.png"), "to": "directx"}]
    manifest.write_text("\n".join(json.dumps(r) for r in lines) + "\n")
    code, _, err = run("batch", str(manifest))
    assert code == 1 and "row 2" in err and "gone.png" in err
    assert sorted(_bytes(tmp_path / "o")) == ["a.png"]  # c and d fail too: a height map is no normal map
    rows = {r["row"]: r["status"] for r in json.loads("[" + ",".join(
        (tmp_path / "o" / LEDGER).read_text().splitlines()) + "]")}
    assert rows == {1: "done", 2: "failed", 3: "failed", 4: "failed"}


def test_grouping_keeps_the_task_count_useful():
    from normalkit.batch import Job, group_jobs

    jobs = [Job.make(i, "generate", {"input": f"/none/{i}.png"}, f"/o/{i}.png") for i in range(1000)]
    groups = group_jobs(jobs, workers=4)
    assert sum(map(len, groups)) == 1000 and [j for g in groups for j in g] == jobs
    assert 16 <= len(groups) <= 1000 and max(map(len, groups)) <= 1000 // 16
    bakes = [Job.make(i, "bake", {"high": ["h"], "low": "l"}, f"/o/{i}.png") for i in range(5)]
    assert [len(g) for g in group_jobs(bakes, workers=2)] == [1] * 5


@pytest.mark.skipif(shutil.which("dask") is None and not Path(sys.executable).with_name("dask").exists(),
                    reason="the dask command is not installed")
def test_workers_option_starts_a_local_cluster(tmp_path):
    src = _textures(tmp_path / "in", 3)
    code, _, err = run("generate", *map(str, src), "-o", str(tmp_path / "out"), "--workers", "2")
    assert code == 0 and "Dask cluster at" in err and len(_bytes(tmp_path / "out")) == 3, err
    import re

    assert all(re.match(r"\d+(/\d+)? jobs?\b", line) for line in err.splitlines()), err  # normalkit's lines only


def test_ctrl_c_stops_cleanly_and_resume_finishes(tmp_path):
    src = _textures(tmp_path / "in", 16, size=512)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "normalkit", "generate", *map(str, src), "-o", str(out), "--detail", "all",
           "--blur", "2", "--dequantize"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not ((out / LEDGER).exists() and len(_ledger(out)) >= 2):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    records = _ledger(out)  # every line whole, every listed output there with its hash
    import hashlib

    for r in records:
        assert r["status"] == "done" and hashlib.sha256(Path(r["output"]).read_bytes()).hexdigest() == \
            r["output_sha256"]
    written = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert len(written) == len(records) < 16  # nothing finished unrecorded, nothing partial
    assert [p.name for p in out.iterdir() if p.name.startswith(".") and p.name != LEDGER] == []
    code, _, err = run("generate", *map(str, src), "-o", str(out), "--detail", "all", "--blur", "2",
                       "--dequantize", "--resume")
    assert code == 0 and f"{16 - len(records)} job(s)" in err, err
    assert len(_bytes(out)) == 16
