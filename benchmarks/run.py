"""normalkit benchmarks: every figure printed beside its baseline measured in the same run.

    .venv/bin/python benchmarks/run.py [--size 4096] [--repeat 7] [--only generate,cli]

Medians of ``--repeat`` runs; the machines are shared and noisy, so read the ratios.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np


def median_time(fn: Callable[[], object], repeat: int) -> float:
    fn()  # warm-up (numba compilation, caches)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def numpy_sobel_baseline(h8: np.ndarray, strength: float = 1.0) -> np.ndarray:
    """The plain NumPy way: wrap-pad a float32 copy, slice, normalise."""
    h = np.pad(h8.astype(np.float32) / 255, 1, mode="wrap")
    gx = ((h[:-2, 2:] + 2 * h[1:-1, 2:] + h[2:, 2:]) - (h[:-2, :-2] + 2 * h[1:-1, :-2] + h[2:, :-2])) / 8
    gy = ((h[2:, :-2] + 2 * h[2:, 1:-1] + h[2:, 2:]) - (h[:-2, :-2] + 2 * h[:-2, 1:-1] + h[:-2, 2:])) / 8
    n = np.stack([-strength * gx, strength * gy, np.ones_like(gx)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def report(name: str, value: float, baseline_name: str, baseline: float, unit: str = "s") -> None:
    print(f"{name:<44} {value:8.3f} {unit}   {baseline_name:<34} {baseline:8.3f} {unit}   "
          f"ratio {baseline / value:5.2f}x", flush=True)


def bench_generate(size: int, repeat: int) -> None:
    from normalkit.generate import normals_from_height

    h8 = (np.random.default_rng(0).random((size, size)) * 255).astype(np.uint8)
    ours = median_time(lambda: normals_from_height(h8, strength=1.0, kernel="sobel", edges="wrap"), repeat)
    base = median_time(lambda: numpy_sobel_baseline(h8), max(3, repeat // 2))
    err = np.abs(normals_from_height(h8, strength=1.0) - numpy_sobel_baseline(h8)).max()
    report(f"normals_from_height {size}² u8 sobel (compute)", ours, "plain NumPy slicing (same run)", base)
    print(f"    max |difference| to the NumPy baseline: {err:.2e}")


def _height_png(tmp: Path, size: int) -> Path:
    from normalkit.io import write_image
    from normalkit.textures import value_noise

    h = 0.7 * value_noise(size, 64, 1) + 0.3 * value_noise(size, 512, 2)
    return write_image(tmp / "height.png", np.round(h * 255).astype(np.uint8), overwrite=True)


def _run(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t


def bench_cli(size: int, repeat: int) -> None:
    exe = Path(sys.executable).with_name("normalkit")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        src = _height_png(tmp, size)
        ours_cmd = [str(exe), "generate", str(src), "-o", str(tmp / "ours.png"), "--strength", "4", "--force"]
        _run(ours_cmd)  # warm the numba cache
        ours = statistics.median(_run(ours_cmd) for _ in range(repeat))
        peak = _peak_rss_mb(ours_cmd)
        gegl = shutil.which("gegl")
        if gegl:
            gegl_cmd = [gegl, str(src), "--", "gegl:normal-map", "scale=4", "tileable=true", "gegl:png-save",
                        f"path={tmp / 'gegl.png'}", "bitdepth=8", "compression=1"]
            base = statistics.median(_run(gegl_cmd) for _ in range(max(3, repeat // 2)))
            report(f"normalkit generate {size}² PNG -> 8-bit PNG", ours, "gegl:normal-map (same run)", base)
        else:
            print(f"normalkit generate {size}² PNG -> 8-bit PNG        {ours:8.3f} s   (gegl not installed)")
        print(f"    peak memory of that process: {peak:.0f} MB")


def bench_check(size: int, repeat: int) -> None:
    """`check` of a size² map beside `generate` of the same size (the issue's yardstick): time and peak memory
    of each whole process; check works strip by strip, so its memory stays bounded as the map grows."""
    exe = Path(sys.executable).with_name("normalkit")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        src = _height_png(tmp, size)
        gen_cmd = [str(exe), "generate", str(src), "-o", str(tmp / "n.png"), "--strength", "4", "--force"]
        _run(gen_cmd)
        check_cmd = [str(exe), "check", str(tmp / "n.png")]
        _run(check_cmd)
        ours = statistics.median(_run(check_cmd) for _ in range(repeat))
        base = statistics.median(_run(gen_cmd) for _ in range(repeat))
        report(f"normalkit check {size}² 8-bit PNG", ours, "normalkit generate, same size (same run)", base)
        print(f"    peak memory: check {_peak_rss_mb(check_cmd):.0f} MB, generate {_peak_rss_mb(gen_cmd):.0f} MB")


def _peak_rss_mb(cmd: list[str]) -> float:
    """Peak resident memory of ``cmd`` alone: measured by a fresh parent whose only child it is."""
    probe = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, capture_output=True); "
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", probe, *cmd], check=True, capture_output=True, text=True)
    return int(out.stdout) / 1024  # ru_maxrss is in KiB on Linux


def bench_tangents(size: int, repeat: int, mikktspace_dir: Path | None = None) -> None:
    """1M-triangle UV sphere: Lengyel and MikkTSpace, beside the reference mikktspace.c (if its source
    folder is given: --mikktspace-dir) and Blender's calc_tangents (if blender is on PATH)."""
    from normalkit.conventions import mikktspace_uv
    from normalkit.mesh import uv_sphere
    from normalkit.tangents import compute_tangents, lengyel_tangents, mikktspace_indexed

    m = uv_sphere(500, 1000)
    uv = mikktspace_uv(m.uvs[0])
    n = len(m.faces)
    lengyel = median_time(lambda: lengyel_tangents(m.positions, m.normals, m.uvs[0], m.faces), repeat)
    mikk = median_time(lambda: mikktspace_indexed(m.positions, m.normals, uv, m.faces), repeat)
    whole = median_time(lambda: compute_tangents(m), max(3, repeat // 2))
    print(f"tangents, UV sphere of {n} triangles:")
    print(f"    lengyel_tangents                           {lengyel:8.3f} s")
    print(f"    mikktspace_indexed (corner tangents)       {mikk:8.3f} s")
    print(f"    compute_tangents (MikkTSpace + weld)       {whole:8.3f} s")
    if mikktspace_dir is not None:
        ref = _reference_mikktspace_seconds(m, uv, mikktspace_dir)
        report("    mikktspace_indexed vs reference C", mikk, "mikktspace.c -O2, 1 thread (same run)", ref)
    blender = shutil.which("blender")
    if blender:
        from normalkit.io import write_gltf
        from normalkit.scene import Instance, Scene

        with tempfile.TemporaryDirectory() as d:
            glb = Path(d) / "sphere.glb"
            write_gltf(glb, Scene(instances=[Instance(m, np.eye(4))]))
            peer = Path(__file__).with_name("blender_peer.py")
            times = []
            for _ in range(3):
                res = subprocess.run([blender, "-b", "--factory-startup", "--python", str(peer), "--", "tangents",
                                      str(glb)], capture_output=True, text=True, check=True)
                times.append(float(res.stdout.split("seconds=")[1].split()[0]))
        report("    mikktspace_indexed vs Blender", mikk, "Blender 3.4 mesh.calc_tangents()", statistics.median(times))


def _reference_mikktspace_seconds(m, uv: np.ndarray, src: Path) -> float:
    """Time genTangSpaceDefault alone, compiled from the reference source with our test driver."""
    driver = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "mikktspace" / "driver.c"
    with tempfile.TemporaryDirectory() as d:
        exe = Path(d) / "ref"
        subprocess.run(["cc", "-O2", "-DTIME_IT", "-o", str(exe), str(driver), str(src / "mikktspace.c"),
                        f"-I{src}", "-lm"], check=True)
        f = m.faces.reshape(-1)
        blob = (np.array([len(m.faces)], np.int32).tobytes() + np.full(len(m.faces), 3, np.int32).tobytes()
                + m.positions[f].tobytes() + m.normals[f].tobytes() + uv[f].astype(np.float32).tobytes())
        out = subprocess.run([str(exe)], input=blob, capture_output=True, check=True)
        return float(out.stderr.decode().split("seconds=")[1].split()[0])


def bench_render(size: int, repeat: int, pyrender_python: str | None = None) -> None:
    """Frame time at 1920x1080 for a 1M-triangle normal-mapped sphere with 4 lights (render() with its
    read-back of the frame), beside pyrender on the same mesh, textures and lights when its Python is given."""
    from normalkit import scenes
    from normalkit.mesh import uv_sphere
    from normalkit.render import Camera, Light, Renderer, RenderSettings
    from normalkit.tangents import compute_tangents

    sc = scenes.rocks_sphere(size=1024)
    mesh, _ = compute_tangents(uv_sphere(500, 1000))
    sc.instances[0].mesh = mesh.with_(material=0)
    lights = [Light(vector=v) for v in ((-0.6, 0.7, 0.6), (0.8, 0.2, 0.5), (0.0, -0.5, 1.0), (0.3, 1.0, -0.2))]
    cam = Camera(eye=(0.0, 0.6, 3.4), target=(0.0, 0.0, 0.0))
    r = Renderer()
    w, h = 1920, 1080
    for samples in (1, 4):
        s = RenderSettings(size=(w, h), camera=cam, lights=lights, samples=samples)
        t = median_time(lambda s=s: r.render(sc, s), repeat)
        print(f"render 1920x1080, {len(mesh.faces)} triangles, 4 lights, MSAA {samples}: {t * 1000:8.1f} ms/frame "
              f"({1 / t:6.1f} fps) on {r.info}")
    if pyrender_python:
        view, _ = cam.matrices(w / h)
        albedo = (np.asarray(sc.images[0].pixels)).astype(np.uint8)
        normal = np.asarray(sc.images[1].pixels)  # the same 8-bit texels
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "scene.npz"
            np.savez(f, positions=mesh.positions, normals=mesh.normals, uvs=mesh.uvs[0] * np.float32([4, 2]),
                     faces=mesh.faces.astype(np.uint32), tangents=mesh.tangents, albedo=albedo, normal=normal,
                     view=view, lights=np.array([lt.vector for lt in lights]), size=np.array([w, h]))
            env = {**__import__("os").environ, "PYOPENGL_PLATFORM": "egl"}
            out = subprocess.run([pyrender_python, str(Path(__file__).with_name("peer_pyrender.py")), str(f),
                                  str(repeat)], capture_output=True, text=True, check=True, env=env)
        peer = float(out.stdout.strip().splitlines()[-1])
        s = RenderSettings(size=(w, h), camera=cam, lights=lights, samples=1)
        ours = median_time(lambda: r.render(sc, s), repeat)
        report("    normalkit render (MSAA 1)", ours, "pyrender 0.1.45, same scene (same run)", peer)
    r.release()


def bench_bake(size: int, repeat: int) -> None:
    """2048² from the ~1M-triangle bolted panel, whole process (`normalkit bake`, BVH included), beside
    Blender's Cycles selected-to-active tangent-space bake of the same pair (the bake call alone) where
    blender is installed; both maps measured by the same check (verify_bake, 1M points)."""
    from normalkit.bake import verify_bake
    from normalkit.bake.examples import panel_pair
    from normalkit.io import read_image, write_gltf
    from normalkit.scene import Instance, Scene
    from normalkit.tangents import compute_tangents

    high, low = panel_pair(resolution=708)
    low, _ = compute_tangents(low)
    exe = Path(sys.executable).with_name("normalkit")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        hp, lp, ours = tmp / "high.glb", tmp / "low.glb", tmp / "ours.exr"
        write_gltf(hp, Scene(instances=[Instance(high, np.eye(4))]))
        write_gltf(lp, Scene(instances=[Instance(low, np.eye(4))]))
        cmd = [str(exe), "bake", "--high", str(hp), "--low", str(lp), "-o", str(ours), "--size", "2048",
               "--extrusion", "0.1", "--max-distance", "0.1", "--force"]
        _run(cmd)  # warm the numba cache
        t_ours = statistics.median(_run(cmd) for _ in range(max(3, repeat // 2)))
        v_ours = verify_bake(read_image(ours).pixels, high, low, points=1_000_000, extrusion=0.1, max_distance=0.1)
        print(f"bake 2048² from {len(high.faces)} triangles: normalkit whole process {t_ours:.2f} s, "
              f"error mean {v_ours.mean_deg:.4f} deg, p99 {v_ours.p99_deg:.4f}")
        blender = shutil.which("blender")
        if blender:
            out = tmp / "blender.exr"
            peer = Path(__file__).with_name("blender_peer.py")
            res = subprocess.run([blender, "-b", "--factory-startup", "--python", str(peer), "--", "bake", str(hp),
                                  str(lp), str(out), "2048", "0.1", "0.2"], capture_output=True, text=True, check=True)
            t_b = float(res.stdout.split("seconds=")[1].split()[0])
            m = read_image(out).pixels[..., :3].astype(np.float32) * 2 - 1
            v_b = verify_bake(m, high, low, points=1_000_000, extrusion=0.1, max_distance=0.1)
            report("    normalkit bake (whole process)", t_ours, "Blender Cycles bake (call alone)", t_b)
            print(f"    Blender's map: error mean {v_b.mean_deg:.4f} deg, p99 {v_b.p99_deg:.4f}")


BENCHES = {"generate": bench_generate, "cli": bench_cli, "tangents": bench_tangents, "render": bench_render,
           "bake": bench_bake, "check": bench_check}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--only", default=",".join(BENCHES), help="comma-separated: " + ",".join(BENCHES))
    ap.add_argument("--mikktspace-dir", type=Path, help="folder with the reference mikktspace.c/.h")
    ap.add_argument("--pyrender-python", help="a Python with pyrender installed (the render peer)")
    args = ap.parse_args()
    for name in args.only.split(","):
        if name.strip() == "tangents":
            bench_tangents(args.size, args.repeat, args.mikktspace_dir)
        elif name.strip() == "render":
            bench_render(args.size, args.repeat, args.pyrender_python)
        else:
            BENCHES[name.strip()](args.size, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
