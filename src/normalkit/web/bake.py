"""A bake's outputs in the studio: ``normalkit studio --bake REPORT.json`` shows the maps a ``normalkit bake
--report`` wrote (each in the Baked tab) and puts the low-poly, with the baked normal map (and albedo, when
baked), in the 3D view."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import NormalkitError

MAX_REPORT_BYTES = 16 << 20
VECTOR = ("normal", "bent_normals", "object_normals")


@dataclass
class BakeView:
    name: str  #: the low-poly's file name
    y: str  #: the green convention the normal maps were written in
    mesh: dict  #: the 3D view's payload (routes.meshes.view_payload)
    files: dict[str, str] = field(default_factory=dict)  #: map name -> its file, as the report says
    pngs: dict[str, bytes] = field(default_factory=dict)  #: map name -> an 8-bit PNG to look at (made once)
    entries: dict = field(default_factory=dict)  #: the report's "maps" section (ranges, radius...)

    def png(self, name: str) -> bytes:
        if name not in self.files:
            raise NormalkitError(f"map: expected one of {', '.join(self.files)}, got {name[:40]!r}", option="map")
        if name not in self.pngs:
            from ..io.png import encode_png

            self.pngs[name] = encode_png(display(name, self.files[name], self.entries.get(name, {}), self.y),
                                         compression=1)
        return self.pngs[name]


def display(name: str, path: str, entry: dict, y: str) -> np.ndarray:
    """A baked map as 8-bit RGB to look at: integer files as stored (16-bit to 8), float files mapped as the
    8-bit file would store them; tangent-space normal maps in OpenGL's Y+ (the 3D view's)."""
    from ..io import read_image
    from ..shading import linear_to_srgb

    a = read_image(path).pixels
    if a.ndim == 3 and a.shape[2] == 4:
        a = a[..., :3]
    if a.dtype == np.uint16:
        v = a.astype(np.float64) / 65535
    elif a.dtype == np.uint8:
        v = a.astype(np.float64) / 255
    else:  # float: what the integer file would hold
        v = a.astype(np.float64)
        if name in VECTOR:
            v = (v + 1) / 2
        elif name == "height":
            r = float(np.abs(v).max()) or 1.0
            v = 0.5 + 0.5 * v / r
        elif name == "curvature":
            v = 0.5 + 0.5 * np.clip(v * float(entry.get("radius", 1.0)), -1, 1)
        elif name == "albedo":
            v = linear_to_srgb(np.clip(v, 0, 1)).astype(np.float64)
    if name in ("normal", "bent_normals") and y == "directx" and v.ndim == 3:
        v = v.copy()
        v[..., 1] = 1 - v[..., 1]
    if v.ndim == 2:
        v = np.repeat(v[..., None], 3, axis=2)
    return np.round(np.clip(v, 0, 1) * 255).astype(np.uint8)


def load_bake(report: str | Path) -> BakeView:
    """Read a bake's report and its low-poly; refuses what is not one with a line naming the file."""
    from ..ops.meshes import scene_mesh
    from .routes.meshes import view_payload

    p = Path(report)
    try:
        if p.stat().st_size > MAX_REPORT_BYTES:
            raise NormalkitError(f"--bake {p}: larger than {MAX_REPORT_BYTES >> 20} MB: not a bake report")
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise NormalkitError(f"--bake {p}: cannot read it ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise NormalkitError(f"--bake {p}: not JSON (write one with normalkit bake --report)") from None
    inputs, outputs = (data.get("inputs"), data.get("outputs")) if isinstance(data, dict) else (None, None)
    if not isinstance(inputs, dict) or not isinstance(outputs, dict) or not isinstance(inputs.get("low"), str) \
            or not isinstance(outputs.get("normal"), str):
        raise NormalkitError(f"--bake {p}: not a bake report (no inputs.low and outputs.normal; write one with "
                             "normalkit bake --report)")
    from ..bake.kinds import BAKE_MAPS

    files = {}
    for name, path in outputs.items():
        if (name != "normal" and name not in BAKE_MAPS) or not isinstance(path, str):
            raise NormalkitError(f"--bake {p}: outputs.{str(name)[:40]}: not a map bake writes")
        if not Path(path).is_file():
            raise NormalkitError(f"--bake {p}: outputs.{name}: {path} is not there (baked elsewhere?)")
        files[name] = path
    low = inputs["low"]
    mesh = scene_mesh(low, "low-poly")
    y = str(inputs.get("y")) if inputs.get("y") in ("opengl", "directx") else "opengl"
    view = BakeView(Path(low).name, y, view_payload(mesh, Path(low).name), files,
                    entries=data.get("maps") if isinstance(data.get("maps"), dict) else {})
    for name in files:  # read (and refused) before the server starts
        view.png(name)
    return view
