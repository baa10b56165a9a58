"""Peer for benchmarks/run.py: render the same scene with pyrender and print the median frame time.

Runs in its own environment (pyrender pins old PyOpenGL): PYOPENGL_PLATFORM=egl PY peer_pyrender.py SCENE.npz N
SCENE.npz holds positions, normals, uvs, faces, tangents, albedo (uint8) and normal (uint8) textures.
"""

import statistics
import sys
import time

import numpy as np
import pyrender


def main() -> None:
    d = np.load(sys.argv[1])
    repeat = int(sys.argv[2])
    w, h = int(d["size"][0]), int(d["size"][1])
    mat = pyrender.MetallicRoughnessMaterial(
        baseColorTexture=pyrender.Texture(source=d["albedo"], source_channels="RGB"),
        normalTexture=pyrender.Texture(source=d["normal"], source_channels="RGB"), metallicFactor=0.0,
        roughnessFactor=0.6)
    prim = pyrender.Primitive(positions=d["positions"], normals=d["normals"], tangents=d["tangents"],
                              texcoord_0=d["uvs"], indices=d["faces"], material=mat)
    scene = pyrender.Scene(ambient_light=(0.05, 0.05, 0.05))
    scene.add(pyrender.Mesh([prim]))
    pose = np.linalg.inv(d["view"])
    scene.add(pyrender.PerspectiveCamera(yfov=np.radians(40.0), aspectRatio=w / h), pose=pose)
    for direction in d["lights"]:
        z = -direction / np.linalg.norm(direction)
        x = np.cross([0, 1, 0], z) if abs(z[1]) < 0.99 else np.array([1.0, 0, 0])
        x /= np.linalg.norm(x)
        lp = np.eye(4)
        lp[:3, 0], lp[:3, 1], lp[:3, 2] = x, np.cross(z, x), -z
        scene.add(pyrender.DirectionalLight(intensity=1.0), pose=lp)
    r = pyrender.OffscreenRenderer(w, h)
    r.render(scene)  # warm-up: uploads and shader compilation
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        r.render(scene)
        times.append(time.perf_counter() - t)
    print(statistics.median(times))



if __name__ == "__main__":
    main()
