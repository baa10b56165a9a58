"""The maps a bake makes, as one table (no numba here: the command line's options and help read it at start-up;
the kernels are in :mod:`normalkit.bake.maps`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MapKind:
    """One map a bake makes: what it is, how many channels a texel holds, the value of a texel no sample
    reached, whether its samples are unit vectors (their mean renormalised), and where its values come from:
    the bake's hit ("hit"), hemisphere rays from it ("rays", priced by --ao-rays) or the high-poly's
    material ("material")."""

    help: str
    channels: int = 1
    neutral: tuple[float, ...] = (0.0,)
    vector: bool = False
    source: str = "hit"


#: Every map of a bake, by name: the one declaration the tables below are read from
KINDS = {
    "normal": MapKind("the normal map", 3, (0.0, 0.0, 1.0), vector=True),
    "object_normals": MapKind("object-space normals of the high-poly (not tangent space; what engines use for "
                              "static meshes)", 3, (0.0, 0.0, 1.0), vector=True),
    "height": MapKind("signed distance low -> high along the low-poly normal: 16-bit (mid-grey = the low surface, "
                      "the range in the file's metadata and the report) or float scene units (.exr/.npy)"),
    "ao": MapKind("ambient occlusion of the high-poly (--ao-rays cosine-weighted rays up to --ao-distance): "
                  "1 = open sky", neutral=(1.0,), source="rays"),
    "bent_normals": MapKind("the mean unoccluded direction (tangent space, as the normal map)", 3, (0.0, 0.0, 1.0),
                            vector=True, source="rays"),
    "curvature": MapKind("mean curvature of the high-poly: mid-grey flat, white convex (a sphere of "
                         "--curvature-radius), float outputs hold H in 1/scene units"),
    "thickness": MapKind("mean distance into the high-poly (--ao-rays rays inward, capped at --thickness-distance) "
                         "over that distance: 0 thin, 1 thick", source="rays"),
    "id": MapKind("a colour per high-poly part (--id-by mesh) or material, made from its name", neutral=(-1.0,)),
    "albedo": MapKind("the high-poly's base colour (factor x texture x vertex colour) at the hit, sRGB", 3,
                      (0.0, 0.0, 0.0), source="material"),
    "roughness": MapKind("the high-poly's roughness (factor x metallic-roughness texture G) at the hit",
                         neutral=(1.0,), source="material"),
    "metallic": MapKind("the high-poly's metalness (factor x metallic-roughness texture B) at the hit",
                        source="material"),
}
#: The maps ``bake`` writes beside the normal map, by name: what each is (the docs and the CLI's help)
BAKE_MAPS = {name: k.help for name, k in KINDS.items() if name != "normal"}
MATERIAL_MAPS = tuple(name for name, k in KINDS.items() if k.source == "material")
RAY_MAPS = tuple(name for name, k in KINDS.items() if k.source == "rays")
CHANNELS = {name: k.channels for name, k in KINDS.items()}
NEUTRAL = {name: k.neutral for name, k in KINDS.items()}
VECTOR_MAPS = tuple(name for name, k in KINDS.items() if k.vector)
#: The ranges of the bake maps' options, stated once (BakeOptions declares them, MapSettings checks them)
AO_RAYS = (1, 4096)
ID_BY = ("mesh", "material")
