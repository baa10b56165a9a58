"""Operations on meshes: tangents, info, bake (see :mod:`normalkit.ops.maps` for the shape of an operation)."""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import IO, Any

from ..bake.kinds import AO_RAYS, ID_BY
from ..errors import NormalkitError
from ..generate.options import GREEN
from ..options import Options, option
from ._files import check_output, naming, write_report
from ._result import Result

PathLike = str | os.PathLike
MESH_SUFFIXES = (".glb", ".gltf", ".usda", ".usdc", ".usd", ".usdz")  #: what ``tangents`` writes: glTF, or USD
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
    ao_rays: int = option(64, "hemisphere rays per sample for --ao, --bent-normals and --thickness", lo=AO_RAYS[0],
                          hi=AO_RAYS[1], metavar="N")
    ao_distance: float | None = option(None, "how far AO rays look for occluders (default 10% of the low-poly's "
                                       "bounding-box diagonal)", lo=0, lo_open=True, metavar="D", unit="scene units")
    ao_low: bool = option(False, "the low-poly occludes AO rays too (by default only the high-poly does)")
    thickness_distance: float | None = option(None, "thickness rays stop here; as thick reads 1 (default 10% of the "
                                              "diagonal)", lo=0, lo_open=True, metavar="D", unit="scene units")
    curvature_radius: float | None = option(None, "a convex sphere of this radius reads white in --curvature "
                                            "(default 2% of the diagonal)", lo=0, lo_open=True, metavar="R",
                                            unit="scene units")
    id_by: str = option("mesh", "what --id colours: each high-poly part (mesh) or material", choices=ID_BY)
    match_names: bool = option(False, "a low-poly part takes rays only from the high-poly parts of its name "
                               "(body_low from body_high)")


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
    """Compute tangents for every primitive of a mesh file and write glTF with TANGENT (or USD with a
    ``primvars:tangents``, for a .usda/.usdc/.usd/.usdz output)."""
    options = TangentsOptions.of(options)  # the options, or a mapping of them by name
    from ..io import load_scene, write_gltf
    from ..tangents import compute_tangents

    dst = check_output(output, suffixes=MESH_SUFFIXES, overwrite=overwrite)
    textures = dst.with_name(f"{dst.stem}_textures")  # where .usda/.usdc put their images
    if dst.suffix.lower() in (".usda", ".usdc", ".usd") and textures.exists() and not overwrite:
        raise NormalkitError(f"output {dst}: {textures} exists (pass --force to replace it)", option="output",
                             file=str(dst))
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
    if Path(output).suffix.lower() in (".usda", ".usdc", ".usd", ".usdz"):
        from ..io.usd import write_usd

        path = write_usd(output, scene, overwrite=overwrite)
    else:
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
    options = InfoOptions.of(options)  # the options, or a mapping of them by name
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
                 "convention": _convention_of(scene, mt.normal_texture.image),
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


def _convention_of(scene: Any, index: int) -> dict | None:
    """The green convention the model's normal map looks like (normalkit.maps.detect_convention), as ``check``
    says it: what a file format that does not record it (FBX, OBJ, USD) leaves to be found out."""
    import numpy as np

    from ..codec import decode
    from ..io import decode_image_bytes
    from ..maps import detect_convention

    if not 0 <= index < len(scene.images):
        return None
    im = scene.images[index]
    try:
        pixels = np.asarray(im.pixels) if im.pixels is not None else decode_image_bytes(im.data)
    except NormalkitError:
        return None
    if pixels.ndim != 3 or pixels.shape[2] < 3:
        return None
    if pixels.dtype.kind == "f":  # a map made in memory: texels (n + 1) / 2
        normals = pixels[..., :3].astype(np.float32) * 2 - 1
    else:
        normals = decode(pixels[..., :3], normalize=False)
    guess, confidence = detect_convention(normals)
    return {"looks": guess, "confidence": round(float(confidence), 3)}


def _image_of(ref: Any) -> int | None:
    return None if ref is None else ref.image


def scene_parts(path: PathLike, what: str, *, looks: bool = False,
                scene: Any = None) -> tuple[list[Any], list[str], list[Any]]:
    """The primitives of a mesh file in world space, each named by its node (else its mesh), the names of their
    materials, and with ``looks`` each one's :class:`~normalkit.bake.maps.Look` (its textures decoded; else
    None): the parts of a bake (their UV set 0, which they share). ``scene``: the file's scene, if loaded."""
    from ..io import load_scene

    if scene is None:
        scene = load_scene(path)
    with naming(str(path)):
        meshes = [inst.mesh.transformed(inst.world).with_(name=inst.name or inst.mesh.name or Path(path).stem)
                  for inst in scene.instances]
        if len({(m.uv is None, m.normals is None) for m in meshes}) > 1:
            raise NormalkitError(f"the {what}'s primitives differ in their attributes; give them UVs and normals")
        if any((m.tangents is None) != (meshes[0].tangents is None) for m in meshes):
            meshes = [m.with_(tangents=None) for m in meshes]
    mats = scene.materials

    def material(m: Any) -> Any:
        return mats[m.material] if m.material is not None and 0 <= m.material < len(mats) else None

    names = [(mt.name or f"material {m.material}") if (mt := material(m)) is not None else "" for m in meshes]
    found = [_look(scene, material(m), path) if looks else None for m in meshes]
    return meshes, names, found


def _look(scene: Any, mat: Any, path: PathLike) -> Any:
    """A material's Look: factors, and its base colour (sRGB -> linear) and metallic-roughness textures as
    floats."""
    import numpy as np

    from ..bake.maps import Look
    from ..io import decode_image_bytes
    from ..shading import srgb_to_linear

    if mat is None:
        return None
    cache: dict[int, Any] = {}

    def texture(ref: Any, srgb: bool) -> tuple[Any, tuple[int, Any]]:
        if ref is None or not 0 <= ref.image < len(scene.images):
            return None, (0, np.eye(3))
        if ref.image not in cache:
            im = scene.images[ref.image]
            a = np.asarray(im.pixels) if im.pixels is not None else decode_image_bytes(
                im.data, what=f"{path}: image {ref.image} ({im.name or im.mime_type})")
            cache[ref.image] = a
        a = cache[ref.image]
        a = a.astype(np.float32) / (65535.0 if a.dtype == np.uint16 else 255.0 if a.dtype == np.uint8 else 1.0)
        if a.ndim == 2:
            a = a[..., None]
        if srgb:
            a = a.copy()
            a[..., :3] = srgb_to_linear(a[..., :3])
        return a, (ref.texcoord, ref.uv_matrix())

    base, base_uv = texture(mat.base_color_texture, True)
    mr, mr_uv = texture(mat.metallic_roughness_texture, False)
    return Look(base_color=tuple(mat.base_color), base_texture=base, base_uv=base_uv, metallic=mat.metallic,
                roughness=mat.roughness, mr_texture=mr, mr_uv=mr_uv)


def scene_mesh(path: PathLike, what: str) -> Any:
    """All primitives of a mesh file in world space, merged into one mesh (the UV set 0 they share)."""
    from ..mesh import merge

    meshes, _, _ = scene_parts(path, what)
    return meshes[0] if len(meshes) == 1 else merge(meshes, name=Path(path).stem)


def bake(high: list[PathLike], low: PathLike, output: PathLike, options: BakeOptions = BakeOptions(), *,  # noqa: B008
         cage: PathLike | None = None, report: PathLike | None = None, overwrite: bool = False,
         progress: IO[str] | None = None, also: Mapping[str, PathLike] | None = None,
         verify_image: PathLike | None = None) -> Result:
    """Bake the high-poly meshes' normals into the low-poly's tangent-space normal map (its UV set 0).

    ``also`` writes the other maps of the same rays beside it (:data:`normalkit.bake.maps.BAKE_MAPS`:
    ``{"ao": "ao.png", "curvature": "c.png"}``). With ``verify`` the written texels are measured as a renderer
    would show them, before anything is written (a failure leaves nothing); every output is checked before the
    work and a failure leaves none of them. ``verify_image`` (implies ``verify``) receives the per-texel error
    (a heat image: black 0 deg, white 10 deg and more; .exr/.npy: degrees as floats). ``report`` (a .json file)
    receives the report; ``progress`` a progress bar."""
    options = BakeOptions.of(options)  # the options, or a mapping of them by name
    from ..bake import MapSettings, bake_normals, merge_high, verify_bake
    from ..bake.kinds import BAKE_MAPS
    from ..io import FLOAT_SUFFIXES, WRITE_SUFFIXES, write_normal_map
    from .maps import extra_outputs

    o = options
    dst = check_output(output, suffixes=WRITE_SUFFIXES, overwrite=overwrite)
    if dst.suffix.lower() == ".tga" and o.bits != 8:
        raise NormalkitError(f"output {dst}: TGA holds 8 bits per channel; use .png or .tif with --bits 16",
                             option="output", file=str(dst))
    extra = extra_outputs(also, dst, overwrite, BAKE_MAPS, "bake")
    for name, p in extra.items():
        if p.suffix.lower() == ".tga" and o.bits != 8 and name != "height":
            flag = "--" + name.replace("_", "-")
            raise NormalkitError(f"{flag} {p}: TGA holds 8 bits per channel; use .png or .tif with --bits 16",
                                 option=flag, file=str(p))
    if report is not None:
        check_output(report, suffixes=(".json",), overwrite=overwrite, option="report")
    if verify_image is not None:
        check_output(verify_image, suffixes=WRITE_SUFFIXES, overwrite=overwrite, option="verify_image")
        o = replace(o, verify=True)
    t0 = time.perf_counter()
    from ..bake.kinds import MATERIAL_MAPS

    low_parts, _, _ = scene_parts(low, "low-poly")
    highs: list[Any] = []
    materials: list[str] = []
    looks: list[Any] = []
    for h in high:
        meshes, mats, found = scene_parts(h, "high-poly", looks=any(m in MATERIAL_MAPS for m in extra))
        highs += meshes
        materials += mats
        looks += found
    cage_mesh = scene_mesh(cage, "cage") if cage else None
    load_s = time.perf_counter() - t0
    settings = MapSettings(maps=tuple(extra), rays=o.ao_rays, ao_distance=o.ao_distance, ao_low=o.ao_low,
                           thickness_distance=o.thickness_distance, id_by=o.id_by)
    with naming("bake"):
        if len(low_parts) > 1 and not o.match_names:  # one mesh, as the cage and the tangents see it
            low_parts = [scene_mesh(low, "low-poly")]
        result = bake_normals(merge_high(highs, materials, looks), low_parts, size=o.size, extrusion=o.extrusion,
                              max_distance=o.max_distance, cage=cage_mesh, samples=o.samples, padding=o.padding,
                              progress=progress, maps=settings, match_names=o.match_names)
    rep = result.report
    summary = rep.to_dict()
    lines = []
    v = None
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
        if v.worst:
            lines.append("verify: worst texels (column, row from the top): " + ", ".join(
                f"({t['texel'][0]}, {t['texel'][1]}) {t['mean_deg']:.2f} deg" for t in v.worst[:3]))
    t = time.perf_counter()
    outputs: list[Path] = []
    try:
        outputs.append(Path(write_normal_map(dst, result.normals, bits=o.bits, y=o.y, overwrite=overwrite)))
        for name, p in extra.items():
            outputs.append(write_bake_map(p, name, result, o, summary["maps"][name], overwrite=overwrite))
        if verify_image is not None and v is not None and v.error is not None:
            from ..bake.verify import ERROR_SCALE, error_image
            from ..io import write_image

            floats = Path(verify_image).suffix.lower() in FLOAT_SUFFIXES
            outputs.append(write_image(verify_image, v.error if floats else error_image(v.error),
                                       meta={"normalkit:verify": "mean angular error per texel, degrees" if floats
                                             else f"black 0 deg .. white {ERROR_SCALE:g} deg, dark blue: no point"},
                                       overwrite=overwrite))
    except BaseException:  # all of them or none (an interrupt included)
        for p in outputs:
            p.unlink(missing_ok=True)
        raise
    rep.seconds["load"] = round(load_s, 3)
    rep.seconds["write"] = round(time.perf_counter() - t, 3)
    summary["seconds"] = rep.seconds
    # what was baked from what (absolute paths: `normalkit studio --bake REPORT.json` shows them)
    summary["inputs"] = {"high": [str(Path(h).resolve()) for h in high], "low": str(Path(low).resolve()),
                         "cage": str(Path(cage).resolve()) if cage else None, "y": o.y}
    summary["outputs"] = {"normal": str(Path(outputs[0]).resolve()),
                          **{name: str(p.resolve()) for name, p in extra.items()}}
    if report is not None:
        outputs.append(write_report(report, summary, dst, overwrite=overwrite, indent=2))
    fb = rep.fallbacks
    lines.append(f"wrote {dst}: {rep.size[0]}x{rep.size[1]}, {rep.texels_covered} texels covered, {rep.misses} "
                 f"misses, {sum(fb.values())} fall-backs ({fb.get('outward', 0)} outward hits, "
                 f"{fb.get('nearest', 0)} nearest-point fills), {sum(rep.seconds.values()):.2f} s")
    if extra:
        lines.append("wrote " + ", ".join(f"{p} ({name.replace('_', ' ')})" for name, p in extra.items()))
    return Result(outputs=outputs, report=summary, notes=list(rep.notes), warnings=list(rep.warnings),
                  summary="\n".join(lines), data=result)


def write_bake_map(path: Path, name: str, result: Any, options: BakeOptions, entry: dict, *,
                   overwrite: bool = False) -> Path:
    """One of the other maps of a bake in its file type; ``entry`` (the report's line for it) gains how to read
    the stored values, which the file's metadata says too."""
    import numpy as np

    from ..bake.maps import id_colour
    from ..codec import encode
    from ..io import FLOAT_SUFFIXES, write_image, write_normal_map

    o = options
    v = result.maps[name]
    floats = path.suffix.lower() in FLOAT_SUFFIXES
    top = 65535 if o.bits == 16 else 255
    dtype = np.uint16 if o.bits == 16 else np.uint8
    if name == "bent_normals":  # tangent space, in the map's convention, as the normal map
        return Path(write_normal_map(path, v, bits=o.bits, y=o.y, overwrite=overwrite))
    if name == "object_normals":
        meta = {"normalkit:space": "object (unpack rgb * 2 - 1; no green convention)"}
        pixels = v if floats else encode(v, bits=o.bits)
    elif name == "height":
        r = max(abs(entry.get("min", 0.0)), abs(entry.get("max", 0.0))) or 1.0
        if floats:
            meta = {"normalkit:height": "scene units, positive above the low-poly"}
            pixels = v[..., 0]
        else:
            entry["stored"] = f"scene units = (value - 0.5) * {2 * r:.9g}, value in [0, 1]"
            meta = {"normalkit:height": entry["stored"]}
            pixels = np.round(np.clip(0.5 + 0.5 * v[..., 0] / r, 0, 1) * 65535).astype(np.uint16)
    elif name == "curvature":
        lo, hi = result.low.bounds()
        radius = o.curvature_radius or 0.02 * (float(np.linalg.norm(hi - lo)) or 1.0)
        entry["radius"] = radius
        if floats:
            meta = {"normalkit:curvature": "mean curvature, 1/scene units, positive convex"}
            pixels = v[..., 0]
        else:
            entry["stored"] = f"mean curvature = (value - 0.5) * 2 / {radius:.9g}, clipped at a radius of {radius:.9g}"
            meta = {"normalkit:curvature": entry["stored"]}
            pixels = np.round(np.clip(0.5 + 0.5 * v[..., 0] * radius, 0, 1) * top).astype(dtype)
    elif name == "id":
        names = entry["names"]
        table = np.array([id_colour(n) for n in names] + [(0, 0, 0)], np.float64)
        idx = v[..., 0].astype(np.int64)
        rgb = table[np.where(idx < 0, len(names), idx)]
        entry["colours"] = {n: "#{:02x}{:02x}{:02x}".format(*id_colour(n)) for n in names}
        meta = {"normalkit:id": f"sRGB colour per {o.id_by} name (the report lists them)"}
        pixels = (rgb / 255).astype(np.float32) if floats else np.round(rgb / 255 * top).astype(dtype)
    elif name == "albedo":  # linear means, stored as sRGB (floats stay linear, as EXR is)
        from ..shading import linear_to_srgb

        meta = {"normalkit:albedo": "base colour, sRGB" if not floats else "base colour, linear"}
        pixels = v if floats else np.round(np.clip(linear_to_srgb(np.clip(v, 0, 1)), 0, 1) * top).astype(dtype)
    elif name in ("roughness", "metallic"):
        meta = {f"normalkit:{name}": "linear, glTF's factor x texture"}
        pixels = v[..., 0] if floats else np.round(np.clip(v[..., 0], 0, 1) * top).astype(dtype)
    else:  # ao, thickness: [0, 1]
        meta = {f"normalkit:{name}": f"{entry['rays']} rays to {entry['distance']:.6g} scene units" +
                (", 1 = open sky" if name == "ao" else ", 1 = at least that thick")}
        pixels = v[..., 0] if floats else np.round(np.clip(v[..., 0], 0, 1) * top).astype(dtype)
    return Path(write_image(path, pixels, meta=meta, overwrite=overwrite))
