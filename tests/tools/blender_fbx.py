"""Blender (Debian's 3.4) as the FBX author for the tests: import a glTF, export it as FBX the way an artist
does, and dump what Blender itself holds per face corner, so the test compares normalkit's reading of the FBX
with Blender's own data (not with normalkit's). Run inside Blender:

    blender -b --factory-startup --python tests/tools/blender_fbx.py -- MODEL.glb OUT.fbx OUT.npz

OUT.npz holds, per face corner in Blender's order (objects by name, then polygons, then loops), in glTF's
conventions (the importer's axis change undone: glTF x, y, z = Blender x, z, -y; v = 1 - v): ``position``
(world), ``normal``, ``uv``, ``tangent`` (Blender's MikkTSpace, ``calc_tangents``) and ``sign`` (its
bitangent sign), and ``names`` (the objects, in order). Images are given file names before the export, so the
FBX embeds each one once under its own name.
"""

import sys

import numpy as np

np.bool = bool  # Debian's Blender 3.4 glTF importer still uses np.bool
import bpy  # noqa: E402

src, out_fbx, out_npz = sys.argv[sys.argv.index("--") + 1:][:3]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=src)
for i, img in enumerate(bpy.data.images):  # packed images without names would share one embedded file
    img.name = f"texture{i}"
    img.filepath_raw = f"//texture{i}.png"
bpy.ops.export_scene.fbx(filepath=out_fbx, path_mode="COPY", embed_textures=True, use_tspace=True,
                         object_types={"MESH", "EMPTY"})

to_gltf = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], np.float64)
rows = {k: [] for k in ("position", "normal", "uv", "tangent", "sign")}
names = []
deps = bpy.context.evaluated_depsgraph_get()
for obj in sorted((o for o in bpy.data.objects if o.type == "MESH"), key=lambda o: o.name):
    mesh = obj.data
    mesh.calc_normals_split()
    has_uv = mesh.uv_layers.active is not None
    if has_uv:
        mesh.calc_tangents()
    uv = mesh.uv_layers.active.data if has_uv else None  # fetched again after calc_tangents
    world = np.array(obj.matrix_world, np.float64)
    normal_m = np.linalg.inv(world[:3, :3]).T
    for poly in mesh.polygons:
        for li in poly.loop_indices:
            loop = mesh.loops[li]
            p = world[:3, :3] @ np.array(mesh.vertices[loop.vertex_index].co) + world[:3, 3]
            n = normal_m @ np.array(loop.normal)
            t = world[:3, :3] @ np.array(loop.tangent if has_uv else (0.0, 0.0, 0.0))
            rows["position"].append(to_gltf @ p)
            rows["normal"].append(to_gltf @ (n / np.linalg.norm(n)))
            rows["tangent"].append(to_gltf @ (t / max(np.linalg.norm(t), 1e-30)))
            rows["sign"].append(loop.bitangent_sign if has_uv else 0.0)
            u, v = uv[li].uv if uv is not None else (0.0, 1.0)
            rows["uv"].append((u, 1.0 - v))
    names.append(obj.name)
np.savez_compressed(out_npz, names=np.array(names), **{k: np.array(v, np.float32) for k, v in rows.items()})
print(f"wrote {out_fbx} and {out_npz}: {len(rows['sign'])} corners")
