"""Operations on meshes: tangents, info, bake (see :mod:`normalkit.ops.maps` for the shape of an operation)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ..errors import NormalkitError
from ..generate.options import GREEN
from ..options import Options, option
from ._files import check_output, naming, write_report
from ._result import Result

PathLike = str | os.PathLike
MESH_SUFFIXES = (".glb", ".gltf")
TANGENT_METHODS = ("mikktspace", "lengyel")


@dataclass(frozen=True)
class TangentsOptions(Options):
    operation = "tangents"
    method: str = option("mikktspace", "mikktspace: what Blender and glTF tools use; lengyel: the lecture's "
                         "per-vertex sums", choices=TANGENT_METHODS)


@dataclass(frozen=True)
class InfoOptions(Options):
    operation = "info"


@dataclass(frozen=True)
class BakeOptions(Options):
    operation = "bake"
    size: int = option(1024, "texels on a side", lo=1, hi=16384, metavar="N")
    extrusion: float | None = option(None, "ray start above the surface (default 2% of the low-poly's "
                                     "bounding-box diagonal)", lo=0, metavar="E", unit="scene units")
    max_distance: float | None = option(None, "how far below the surface rays reach (default 4% of the diagonal)",
                                        lo=0, lo_open=True, metavar="D", unit="scene units")
    samples: int = option(1, "jittered samples per texel", lo=1, hi=64, metavar="N")
    padding: int = option(16, "dilate islands by this many texels", lo=0, hi=4096, metavar="PX")
    y: str = option("opengl", "green convention written", choices=GREEN)
    bits: int = option(8, "integer output depth", choices=(8, 16))
    verify: bool = option(False, "measure the angular error as a renderer would show it")
    verify_points: int = option(1_000_000, "random surface points for --verify", lo=1, hi=100_000_000, metavar="N")


def tangent_kernels(method: str) -> tuple:
    """The numba kernels a method runs (for the first-run note)."""
    if method == "lengyel":
        from ..tangents.lengyel import _lengyel_kernel

        return (_lengyel_kernel,)
    from ..tangents import _mikk_kernel as mk

    return tuple(getattr(mk, n) for n in dir(mk) if hasattr(getattr(mk, n), "_cache"))


def tangent_uv_set(scene: Any, mesh: Any) -> int:
    """The UV set a mesh's tangents come from: its normal texture's (glTF 3.7.2.1: tangents SHOULD be computed
    from the set the normal texture reads), else 0."""
    mats = scene.materials
    mat = mats[mesh.material] if mesh.material is not None and 0 <= mesh.material < len(mats) else None
    k = mat.normal_texture.texcoord if mat is not None and mat.normal_texture is not None else 0
    return k if k < len(mesh.uvs) else 0


def each_primitive(scene: Any, make: Any) -> None:
    """``inst.mesh = make(inst.mesh)`` for every instance, each source primitive once even where several nodes
    place it (they share the result)."""
    done: dict = {}
    for inst in scene.instances:
        key = inst.source if inst.source != (-1, -1) else id(inst.mesh)
        if key not in done:
            done[key] = make(inst.mesh)
        inst.mesh = done[key]


def tangents(input: PathLike, output: PathLike, options: TangentsOptions = TangentsOptions(), *,  # noqa: A002, B008
             overwrite: bool = False) -> Result:
    """Compute tangents for every primitive of a mesh file and write glTF with TANGENT."""
    from ..io import load_scene, write_gltf
    from ..tangents import compute_tangents

    check_output(output, suffixes=MESH_SUFFIXES, overwrite=overwrite)
    t0 = time.perf_counter()
    scene = load_scene(input)
    totals = {"vertices_in": 0, "vertices_out": 0, "triangles": 0, "degenerate_triangles": 0,
              "negative_w_corners": 0}
    notes: list[str] = []
    count = [0]
    sets: dict[str, int] = {}

    def make(mesh: Any) -> Any:
        uv_set = sets[mesh.name] = tangent_uv_set(scene, mesh)
        with naming(str(input)):
            out, report = compute_tangents(mesh, method=options.method, uv_set=uv_set)
        for k in totals:
            totals[k] += getattr(report, k)
        notes.extend(f"{mesh.name}: {n}" for n in report.notes)
        count[0] += 1
        return out

    each_primitive(scene, make)
    path = write_gltf(output, scene, overwrite=overwrite)
    seconds = round(time.perf_counter() - t0, 3)
    report = {"method": options.method, **totals, "primitives": count[0], "uv_sets": sets, "seconds": seconds,
              "notes": notes, "output": str(output)}
    other = sorted({k for k in sets.values() if k})
    if other:
        notes.append(f"tangents from TEXCOORD_{'/'.join(map(str, other))} where the normal texture reads that set: "
                     + ", ".join(n for n, k in sets.items() if k))
    line = (f"wrote {output}: {totals['triangles']} triangles, {totals['vertices_in']} -> {totals['vertices_out']} "
            f"vertices, {totals['negative_w_corners']} corners with w = -1, {totals['degenerate_triangles']} "
            f"degenerate triangles ({options.method}, {seconds} s)")
    return Result(outputs=[Path(path)], report=report, notes=notes, summary=line)


def info(input: PathLike, options: InfoOptions = InfoOptions()) -> Result:  # noqa: A002, B008
    """What a mesh file holds: primitives, materials, lights, unsupported extensions, bounds (``report``)."""
    from ..io import load_scene

    scene = load_scene(input)
    prims = []
    for inst in scene.instances:
        m = inst.mesh
        attrs = ["POSITION"] + (["NORMAL"] if m.normals is not None else []) + \
            [f"TEXCOORD_{i}" for i in range(len(m.uvs))] + (["TANGENT"] if m.tangents is not None else [])
        prims.append({"name": m.name, "source": list(inst.source), "vertices": len(m.positions),
                      "triangles": len(m.faces), "attributes": attrs, "material": m.material,
                      "has_tangents": m.tangents is not None, "tangent_uv_set": tangent_uv_set(scene, m)})
    mats = [{"name": mt.name, "double_sided": mt.double_sided,
             "normal_map": None if mt.normal_texture is None else {
                 "image": mt.normal_texture.image, "scale": mt.normal_texture.scale,
                 "texcoord": mt.normal_texture.texcoord, "uv_scale": list(mt.normal_texture.uv_scale),
                 "uv_offset": list(mt.normal_texture.offset), "uv_rotation": mt.normal_texture.rotation},
             "base_color_texture": None if mt.base_color_texture is None else mt.base_color_texture.image,
             "base_color": list(mt.base_color), "metallic": mt.metallic, "roughness": mt.roughness,
             "metallic_roughness_texture": _image_of(mt.metallic_roughness_texture),
             "occlusion_texture": _image_of(mt.occlusion_texture), "emissive": list(mt.emissive),
             "emissive_texture": _image_of(mt.emissive_texture), "emissive_strength": mt.emissive_strength,
             "alpha_mode": mt.alpha_mode, "unsupported": list(mt.unsupported)}
            for mt in scene.materials]
    lo, hi = scene.bounds()
    unsupported: dict = {}
    if scene.document is not None:
        from ..io.gltf import unsupported_features

        unsupported = unsupported_features(scene)
    lights = [{"name": lt.name, "type": lt.kind, "intensity": lt.intensity, "color": list(lt.color)}
              for lt in scene.lights]
    report = {"file": str(input), "primitives": prims, "materials": mats, "images": len(scene.images),
              "lights": lights, "unsupported_extensions": unsupported,
              "bounding_box": {"min": lo.tolist(), "max": hi.tolist()}}
    return Result(report=report, data=scene)


def _image_of(ref: Any) -> int | None:
    return None if ref is None else ref.image


def scene_mesh(path: PathLike, what: str) -> Any:
    """All primitives of a mesh file in world space, merged into one mesh (the UV set 0 they share)."""
    from ..io import load_scene
    from ..mesh import merge

    scene = load_scene(path)
    with naming(str(path)):
        meshes = [inst.mesh.transformed(inst.world) for inst in scene.instances]
        if len(meshes) == 1:
            return meshes[0]
        if len({(m.uv is None, m.normals is None) for m in meshes}) > 1:
            raise NormalkitError(f"the {what}'s primitives differ in their attributes; give them UVs and normals")
        if any((m.tangents is None) != (meshes[0].tangents is None) for m in meshes):
            meshes = [m.with_(tangents=None) for m in meshes]
        return merge(meshes, name=Path(path).stem)


def bake(high: list[PathLike], low: PathLike, output: PathLike, options: BakeOptions = BakeOptions(), *,  # noqa: B008
         cage: PathLike | None = None, report: PathLike | None = None, overwrite: bool = False,
         progress: IO[str] | None = None) -> Result:
    """Bake the high-poly meshes' normals into the low-poly's tangent-space normal map (its UV set 0).

    With ``verify`` the written texels are measured as a renderer would show them, before anything is written
    (a failure leaves nothing). ``report`` (a .json file) receives the report; ``progress`` a progress bar."""
    from ..bake import bake_normals, verify_bake
    from ..io import FLOAT_SUFFIXES, WRITE_SUFFIXES, write_normal_map

    o = options
    dst = check_output(output, suffixes=WRITE_SUFFIXES, overwrite=overwrite)
    if dst.suffix.lower() == ".tga" and o.bits != 8:
        raise NormalkitError(f"output {dst}: TGA holds 8 bits per channel; use .png or .tif with --bits 16",
                             option="output", file=str(dst))
    if report is not None:
        check_output(report, suffixes=(".json",), overwrite=overwrite, option="report")
    t0 = time.perf_counter()
    low_mesh = scene_mesh(low, "low-poly")
    highs = [scene_mesh(h, "high-poly") for h in high]
    cage_mesh = scene_mesh(cage, "cage") if cage else None
    load_s = time.perf_counter() - t0
    with naming("bake"):
        result = bake_normals(highs, low_mesh, size=o.size, extrusion=o.extrusion, max_distance=o.max_distance,
                              cage=cage_mesh, samples=o.samples, padding=o.padding, progress=progress)
    rep = result.report
    summary = rep.to_dict()
    lines = []
    if o.verify:  # before anything is written: a failure here leaves nothing behind
        import numpy as np

        from ..codec import decode, encode

        if dst.suffix.lower() in FLOAT_SUFFIXES:
            shown = result.normals
        else:  # check what will be written: the quantised texels
            shown = decode(encode(result.normals, bits=o.bits), normalize=False)
        t = time.perf_counter()  # the low-poly and BVH the bake used: its tangents, no second BVH build
        v = verify_bake(np.asarray(shown), result.high, result.low, points=o.verify_points,
                        extrusion=rep.extrusion, max_distance=rep.max_distance, cage=cage_mesh)
        rep.seconds["verify"] = round(time.perf_counter() - t, 3)
        summary["verify"] = v.to_dict()
        lines.append(f"verify ({v.points} points): mean {v.mean_deg:.4f} deg, p99 {v.p99_deg:.4f}, max "
                     f"{v.max_deg:.3f}; near island borders ({v.border_points} points): mean "
                     f"{v.border_mean_deg:.4f}, p99 {v.border_p99_deg:.4f}, max {v.border_max_deg:.3f}")
    t = time.perf_counter()
    path = write_normal_map(dst, result.normals, bits=o.bits, y=o.y, overwrite=overwrite)
    rep.seconds["load"] = round(load_s, 3)
    rep.seconds["write"] = round(time.perf_counter() - t, 3)
    summary["seconds"] = rep.seconds
    outputs = [Path(path)]
    if report is not None:
        outputs.append(write_report(report, summary, dst, overwrite=overwrite, indent=2))
    fb = rep.fallbacks
    lines.append(f"wrote {dst}: {rep.size[0]}x{rep.size[1]}, {rep.texels_covered} texels covered, {rep.misses} "
                 f"misses, {sum(fb.values())} fall-backs ({fb.get('outward', 0)} outward hits, "
                 f"{fb.get('nearest', 0)} nearest-point fills), {sum(rep.seconds.values()):.2f} s")
    return Result(outputs=outputs, report=summary, notes=list(rep.notes), summary="\n".join(lines), data=result)
