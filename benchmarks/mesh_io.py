"""Loading a mesh as FBX beside loading the same mesh as GLB, in one run.

    python benchmarks/mesh_io.py [--triangles 1000000] [--repeat 3]

The GLB is written by normalkit (a UV sphere with MikkTSpace tangents); the FBX is Blender 3.4's export of
that GLB (tests/tools/blender_fbx.py: tangents on, as an artist exports), made once in the run's temporary
folder. Times are `normalkit.io.load_scene` medians (FBX: the child process that parses with ufbx included), and
the median of ufbx's parse alone, the part no reader on ufbx can avoid.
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from normalkit.io import load_scene, write_gltf
    from normalkit.mesh import uv_sphere
    from normalkit.scene import Instance, Scene
    from normalkit.tangents import compute_tangents

    rows = max(4, int(np.sqrt(args.triangles / 4)))
    mesh, _ = compute_tangents(uv_sphere(rows, 2 * rows))
    blender = shutil.which("blender")
    if not blender:
        print("blender is not installed: no FBX to read")
        return 0
    with tempfile.TemporaryDirectory() as d:
        glb, fbx = Path(d) / "sphere.glb", Path(d) / "sphere.fbx"
        write_gltf(glb, Scene(instances=[Instance(mesh, np.eye(4), name="sphere")]))
        tool = Path(__file__).parents[1] / "tests" / "tools" / "blender_fbx.py"
        subprocess.run([blender, "-b", "--factory-startup", "--python", str(tool), "--", str(glb), str(fbx),
                        str(Path(d) / "dump.npz")], check=True, capture_output=True)
        times = {}
        for path in (glb, fbx):
            load_scene(path)  # warm the page cache and imports
            runs = []
            for _ in range(args.repeat):
                t = time.perf_counter()
                scene = load_scene(path)
                runs.append(time.perf_counter() - t)
            times[path.suffix] = statistics.median(runs)
            tris = sum(len(i.mesh.faces) for i in scene.instances)
            print(f"{path.suffix}: {path.stat().st_size / 1e6:.1f} MB, {tris} triangles, load_scene median "
                  f"{times[path.suffix]:.3f} s")
        print(f"FBX / GLB: {times['.fbx'] / times['.glb']:.2f}x (goal <= 2x)")
        # the floor of any reader built on ufbx: its parse alone (ufbx.load_file, as the child calls it)
        code = ("import time, ufbx; t = time.perf_counter(); ufbx.load_file(__import__('sys').argv[1], "
                "ignore_animation=True, load_external_files=False); print(time.perf_counter() - t)")
        parse = statistics.median(float(subprocess.run([sys.executable, "-c", code, str(fbx)], check=True,
                                                         capture_output=True, text=True).stdout)
                                  for _ in range(args.repeat))
        print(f"ufbx's parse alone: {parse:.3f} s = {parse / times['.glb']:.1f}x GLB's whole load")
    return 0


if __name__ == "__main__":
    sys.exit(main())
