"""Blender 3.4 as a peer, run inside Blender (Debian's package):

    blender -b --factory-startup --python benchmarks/blender_peer.py -- tangents MESH.glb
    blender -b --factory-startup --python benchmarks/blender_peer.py -- bake HIGH LOW OUT.exr SIZE EXTRUSION MAXRAY
    blender -b --factory-startup --python benchmarks/blender_peer.py -- ao HIGH LOW OUT.exr SIZE EXTRUSION MAXRAY \
        SAMPLES DISTANCE SEED

Prints one line "seconds=..." (the call alone, after the import) for benchmarks/run.py to read.
Pitfalls (also in docs/benchmarks.md): np.bool before the glTF importer; no denoising or the bake is empty.
"""

import sys
import time

import numpy as np

np.bool = bool  # Debian's Blender 3.4 glTF importer still uses np.bool
import bpy  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:]


def import_glb(path):
    bpy.ops.import_scene.gltf(filepath=path)
    objs = [o for o in bpy.context.selected_objects if o.type == "MESH"]
    return objs[0]


bpy.ops.wm.read_factory_settings(use_empty=True)
if args[0] == "tangents":
    obj = import_glb(args[1])
    mesh = obj.data
    t = time.perf_counter()
    mesh.calc_tangents()
    print(f"seconds={time.perf_counter() - t:.6f} loops={len(mesh.loops)}")
elif args[0] in ("bake", "ao"):
    high_path, low_path, out, size, extrusion, max_ray = args[1], args[2], args[3], int(args[4]), float(args[5]), \
        float(args[6])
    hi = import_glb(high_path)
    lo = import_glb(low_path)
    img = bpy.data.images.new("bake", size, size, float_buffer=True)
    img.colorspace_settings.name = "Non-Color"
    mat = bpy.data.materials.new("bake")
    mat.use_nodes = True
    node = mat.node_tree.nodes.new("ShaderNodeTexImage")
    node.image = img
    mat.node_tree.nodes.active = node
    lo.data.materials.clear()
    lo.data.materials.append(mat)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    scene.cycles.use_denoising = False
    if args[0] == "ao":  # AO of the high-poly at the rays' hits, SAMPLES rays per texel up to DISTANCE
        scene.cycles.samples = int(args[7])
        scene.cycles.seed = int(args[9])
        scene.world = bpy.data.worlds.new("world")
        scene.world.light_settings.distance = float(args[8])
    bpy.ops.object.select_all(action="DESELECT")
    hi.select_set(True)
    lo.select_set(True)
    bpy.context.view_layer.objects.active = lo
    t = time.perf_counter()
    if args[0] == "ao":
        bpy.ops.object.bake(type="AO", use_selected_to_active=True, cage_extrusion=extrusion,
                            max_ray_distance=max_ray, margin=16, target="IMAGE_TEXTURES")
    else:
        bpy.ops.object.bake(type="NORMAL", use_selected_to_active=True, cage_extrusion=extrusion,
                            max_ray_distance=max_ray, normal_space="TANGENT", margin=16, target="IMAGE_TEXTURES")
    seconds = time.perf_counter() - t
    img.filepath_raw = out
    img.file_format = "OPEN_EXR"
    img.save()
    print(f"seconds={seconds:.6f}")
