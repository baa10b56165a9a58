"""The FBX reading that runs in a child process: ``python -m normalkit.io._fbx_child MODEL.fbx OUT``.

It parses MODEL.fbx with ufbx (its Python binding), converted by ufbx to glTF's axes (right-handed, +Y up) and
metres, and writes what normalkit needs as plain arrays to ``OUT/NAME.npy`` and a description to ``OUT.json`` (or
``{"error": ...}`` there for a file ufbx refuses). :mod:`normalkit.io.fbx` turns them into a Scene.

Why a child process: ufbx 0.0.5's binding hands out the same cached wrapper for an element on every access
without taking a reference for it, so a second access to one element (a node's mesh, then the scene's mesh
list) frees it while it is in use and the interpreter crashes. Here every object fetched is given an extra
reference (kept for the process's life) and the process leaves by ``os._exit``; if ufbx crashes anyway, only
this child dies and the parent refuses the file with one line.
"""

from __future__ import annotations

import ctypes
import json
import os
import sys

import numpy as np

_incref = ctypes.pythonapi.Py_IncRef
_incref.argtypes = [ctypes.py_object]


def keep(x):
    """x, never to be freed (see the module's note)."""
    if x is not None:
        _incref(x)
    return x


def get(obj, name: str):
    return keep(getattr(obj, name))


def items(lst) -> list:
    return [keep(lst[i]) for i in range(len(lst))]


def matrix(m) -> list[list[float]]:
    cols = [m.c0, m.c1, m.c2, m.c3]
    return [[c.x for c in cols], [c.y for c in cols], [c.z for c in cols], [0.0, 0.0, 0.0, 1.0]]


def texture_info(tex, textures: dict, arrays: dict) -> dict | None:
    if tex is None:
        return None
    key = int(get(tex, "element_id"))
    if key not in textures:
        content = bytes(get(tex, "content"))
        entry = {"name": str(get(tex, "name")), "relative_filename": str(get(tex, "relative_filename")),
                 "filename": str(get(tex, "filename")), "embedded": len(content) > 0, "uv_set": str(get(tex, "uv_set"))}
        if content:
            arrays[f"tex{key}"] = np.frombuffer(content, np.uint8)
        textures[key] = entry
    return {"texture": key}


def material_info(mat, textures: dict, arrays: dict) -> dict:
    pbr = get(mat, "pbr")
    fbx = get(mat, "fbx")

    def slot(owner, name):
        return get(owner, name)

    base = slot(pbr, "base_color")
    normal = slot(pbr, "normal_map")
    normal_tex = get(normal, "texture")
    if normal_tex is None:  # Maya/Max write it as the FBX "NormalMap" (or a bump) slot
        normal_tex = get(slot(fbx, "normal_map"), "texture")
    bv = get(base, "value_vec4")
    emission = slot(pbr, "emission_color")
    ev = get(emission, "value_vec4")
    strength = slot(pbr, "emission_factor")
    return {
        "name": str(get(mat, "name")),
        "base_color": [bv.x, bv.y, bv.z, bv.w] if bool(get(base, "has_value")) else [1.0, 1.0, 1.0, 1.0],
        "base_texture": texture_info(get(base, "texture"), textures, arrays),
        "normal_texture": texture_info(normal_tex, textures, arrays),
        "roughness": float(get(slot(pbr, "roughness"), "value_vec4").x),
        "metallic": float(get(slot(pbr, "metalness"), "value_vec4").x),
        "emission": [ev.x, ev.y, ev.z] if bool(get(emission, "has_value")) else [0.0, 0.0, 0.0],
        "emission_factor": float(get(strength, "value_vec4").x) if bool(get(strength, "has_value")) else 1.0,
        "emission_texture": texture_info(get(emission, "texture"), textures, arrays),
    }


def attribute(arrays: dict, prefix: str, attr) -> bool:
    if attr is None or not bool(get(attr, "exists")):
        return False
    # a buffer: no copy through Python; float32 as normalkit keeps them (half the bytes to hand over)
    arrays[prefix + "_v"] = np.asarray(get(attr, "values"), np.float64).astype(np.float32)
    index = get(attr, "indices")  # no buffer: fromiter is 3x faster than asarray here; uint32 as ufbx holds them
    arrays[prefix + "_i"] = np.fromiter(index, np.uint32, count=len(index))
    return True


def main(path: str, out: str) -> int:
    import ufbx

    meta: dict = {}
    try:
        axes = ufbx.CoordinateAxes(ufbx.CoordinateAxis.POSITIVE_X, ufbx.CoordinateAxis.POSITIVE_Y,
                                   ufbx.CoordinateAxis.POSITIVE_Z)
        scene = keep(ufbx.load_file(path, target_axes=axes, target_unit_meters=1.0,
                                    space_conversion=ufbx.SpaceConversion.ADJUST_TRANSFORMS, ignore_animation=True,
                                    load_external_files=False, generate_missing_normals=False))
    except Exception as exc:  # ufbx.Error and its kinds: the file is refused, with ufbx's reason
        meta = {"error": f"{type(exc).__name__}: {exc}".strip()}
        with open(out + ".json", "w") as fh:
            json.dump(meta, fh)
        return 0
    settings = get(scene, "settings")
    arrays: dict = {}
    meshes: dict[int, dict] = {}
    textures: dict[int, dict] = {}
    nodes = []
    for node in items(get(scene, "nodes")):
        mesh = get(node, "mesh")
        if mesh is None:
            continue
        key = int(get(mesh, "element_id"))
        if key not in meshes:
            k = f"m{key}"
            info: dict = {"name": str(get(mesh, "name")), "uv_sets": [], "materials": []}
            attribute(arrays, k + "_pos", get(mesh, "vertex_position"))
            info["normals"] = attribute(arrays, k + "_nrm", get(mesh, "vertex_normal"))
            info["colors"] = attribute(arrays, k + "_col", get(mesh, "vertex_color"))
            for j, uv_set in enumerate(items(get(mesh, "uv_sets"))):
                entry = {"name": str(get(uv_set, "name")),
                         "uv": attribute(arrays, f"{k}_uv{j}", get(uv_set, "vertex_uv")),
                         "tangent": attribute(arrays, f"{k}_tan{j}", get(uv_set, "vertex_tangent")),
                         "bitangent": attribute(arrays, f"{k}_bit{j}", get(uv_set, "vertex_bitangent"))}
                info["uv_sets"].append(entry)
            arrays[k + "_faces"] = np.asarray(get(mesh, "faces"), np.int64).reshape(-1, 2)
            arrays[k + "_fmat"] = np.asarray(get(mesh, "face_material"), np.int64)
            info["materials"] = [material_info(m, textures, arrays) for m in items(get(mesh, "materials"))]
            meshes[key] = info
        nodes.append({"name": str(get(node, "name")), "mesh": key, "world": matrix(get(node, "geometry_to_world")),
                      "visible": bool(get(node, "visible"))})
    meta = {"nodes": nodes, "meshes": {str(k): v for k, v in meshes.items()},
            "textures": {str(k): v for k, v in textures.items()}, "unit_meters": float(get(settings, "unit_meters")),
            "axes": str(get(settings, "axes"))}
    os.makedirs(out)  # one .npy file an array: read back without a zip's copies and checksums
    for name, a in arrays.items():
        np.save(os.path.join(out, name + ".npy"), a)
    with open(out + ".json", "w") as fh:
        json.dump(meta, fh)
    return 0


if __name__ == "__main__":
    try:
        code = main(sys.argv[1], sys.argv[2])
    except BaseException as exc:  # noqa: BLE001 - anything else: say it, to the parent
        try:
            with open(sys.argv[2] + ".json", "w") as fh:
                json.dump({"error": f"{type(exc).__name__}: {exc}"}, fh)
        except OSError:
            pass
        code = 3
    sys.stdout.flush()
    os._exit(code)  # no teardown: the objects kept above are never freed
