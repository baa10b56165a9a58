"""FBX (binary and ASCII) into a :class:`~normalkit.scene.Scene`, through ufbx in a child process
(:mod:`normalkit.io._fbx_child` says why).

What is read, and how it maps to glTF's conventions (docs/conventions.md, "FBX"):

- ufbx converts the file's axes and units to glTF's: right-handed, +Y up, metres (an FBX from Maya in
  centimetres, or from Max with +Z up, lands where the same model's glTF would).
- Polygons are fanned into triangles; each material of a mesh becomes a primitive; a node placing a mesh is an
  instance with its geometry-to-world matrix (pivots, geometric transforms and all), named by the node.
- Attributes are per polygon corner in FBX, as in USD: :mod:`normalkit.io._corners` welds them and states the
  UV flip and the tangent handedness once. Every UV set is kept, in order; the tangents and binormals the file
  holds (Blender's exporter writes MikkTSpace ones with "Tangent Space") become glTF TANGENT.
- Materials: the name, the base colour and its texture (FBX's texture replaces the colour: a textured base
  colour has glTF factor 1), the emission colour, its texture and factor (the factor as glTF's
  KHR_materials_emissive_strength), the normal map (Maya's and Max's "NormalMap" slot
  too), roughness and metalness; textures embedded in the file are read from it, external ones from the model's
  folder only (a path that leaves it is refused).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..errors import NormalkitError
from ..mesh import Mesh
from ..scene import ImageData, Instance, Material, Scene, TextureRef
from ._corners import corner_meshes
from .mtl import mime_of

CHILD_SECONDS = 600  #: the longest a file may take to parse
#: the child's address space: this many bytes per byte of the file, at least CHILD_MIN_BYTES (a file whose
#: counts promise more than it holds fails to allocate there and is refused, the caller's memory untouched)
CHILD_BYTES_PER_FILE_BYTE = 64
CHILD_MIN_BYTES = 2 << 30


def read_fbx(path: Path) -> Scene:
    p = Path(path)
    if not p.is_file():
        raise NormalkitError(f"{p}: no such file")
    try:
        import ufbx  # noqa: F401 - checked here, used in the child
    except ImportError:
        raise NormalkitError(f"{p}: reading FBX needs ufbx (pip install ufbx)") from None
    with tempfile.TemporaryDirectory(prefix="normalkit-fbx-") as tmp:
        out = os.path.join(tmp, "fbx")
        try:
            limit = max(CHILD_MIN_BYTES, CHILD_BYTES_PER_FILE_BYTE * p.stat().st_size)
            res = subprocess.run([sys.executable, "-m", "normalkit.io._fbx_child", str(p), out],
                                 capture_output=True, timeout=CHILD_SECONDS, preexec_fn=lambda: _limit_memory(limit),
                                 env={**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
        except subprocess.TimeoutExpired:
            raise NormalkitError(f"{p}: parsing took longer than {CHILD_SECONDS} s; refused") from None
        meta_path = Path(out + ".json")
        if not meta_path.is_file():
            how = f"signal {-res.returncode}" if res.returncode < 0 else f"status {res.returncode}"
            raise NormalkitError(f"{p}: the FBX reader (ufbx) stopped on this file ({how}); is it a damaged FBX?")
        meta = json.loads(meta_path.read_text())
        if "error" in meta:
            reason = str(meta["error"]).splitlines()[0][:300]
            raise NormalkitError(f"{p}: not a readable FBX file ({reason})")
        arrays = {f.stem: np.load(f) for f in Path(out).glob("*.npy")}
    return _scene(p, meta, arrays)


def _limit_memory(limit: int) -> None:
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = limit if hard == resource.RLIM_INFINITY else min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))


def _scene(p: Path, meta: dict, arrays: dict) -> Scene:
    images: list[ImageData] = []
    image_of: dict[str, int] = {}

    def image(ref: dict | None) -> int | None:
        if ref is None:
            return None
        key = str(ref["texture"])
        if key not in image_of:
            tex = meta["textures"][key]
            data = arrays.get(f"tex{key}")
            if data is not None:
                blob = data.tobytes()
            else:
                blob = _external(p, tex)
                if blob is None:
                    return None
            image_of[key] = len(images)
            images.append(ImageData(blob, mime_of(blob), tex.get("name", "")))
        return image_of[key]

    materials: list[Material] = []
    instances: list[Instance] = []
    made: dict[str, list[tuple[Mesh, int]]] = {}
    for mesh_key, info in meta["meshes"].items():
        mat_index = []
        sets = [s["name"] for s in info["uv_sets"]]
        for m in info["materials"]:
            nt = m.get("normal_texture")
            uv_name = meta["textures"][str(nt["texture"])].get("uv_set", "") if nt else ""
            normal = image(nt)
            base = image(m.get("base_texture"))
            glow = image(m.get("emission_texture"))
            mat_index.append(len(materials))
            # FBX: a texture on a slot replaces its colour (glTF multiplies them): a textured slot's factor is 1
            factor = [1.0, 1.0, 1.0, m["base_color"][3]] if base is not None else m["base_color"]
            emissive = [1.0, 1.0, 1.0] if glow is not None else m["emission"]
            materials.append(Material(
                name=m["name"], base_color=tuple(factor),  # type: ignore[arg-type]
                base_color_texture=None if base is None else TextureRef(base),
                normal_texture=None if normal is None else TextureRef(
                    normal, texcoord=sets.index(uv_name) if uv_name in sets else 0),
                roughness=float(np.clip(m["roughness"], 0, 1)), metallic=float(np.clip(m["metallic"], 0, 1)),
                emissive=tuple(float(c) for c in emissive),  # type: ignore[arg-type]
                emissive_texture=None if glow is None else TextureRef(glow),
                emissive_strength=max(0.0, float(m["emission_factor"]))))
        prefix = f"m{mesh_key}_"
        own = {key[len(prefix):]: v for key, v in arrays.items() if key.startswith(prefix)}
        made[mesh_key] = corner_meshes(p, info["name"], own, len(info["uv_sets"]), mat_index)
    for node in meta["nodes"]:
        if not node.get("visible", True):
            continue
        world = np.asarray(node["world"], np.float64)
        for mesh, part in made[str(node["mesh"])]:
            instances.append(Instance(mesh, world, (int(node["mesh"]), part), name=node["name"]))
    if not instances:
        raise NormalkitError(f"{p}: holds no triangles")
    return Scene(instances=instances, materials=materials or [Material(name="default")], images=images, path=str(p),
                 shading="pbr" if materials else "phong")


def _external(p: Path, tex: dict) -> bytes | None:
    """A texture the FBX names but does not hold: read from the model's folder only (refused outside it)."""
    from .mtl import beside_model

    return beside_model(p, tex.get("relative_filename") or "")
