"""Operations: what normalkit does, as functions of inputs and one frozen options dataclass.

The command line (:mod:`normalkit.cli`), the studio (:mod:`normalkit.web`) and batches (:mod:`normalkit.batch`)
are front ends of these functions; none of them calls another's. Each operation

- takes its inputs (paths), its output (a path) and its options (a :class:`~normalkit.options.Options`
  subclass, declared once: :mod:`normalkit.options`),
- checks everything it can before the work, writes atomically (a file appears complete or not at all),
- returns a :class:`Result` (files written, a JSON-safe report, notes and warnings as sentences), and
- raises :class:`~normalkit.errors.NormalkitError` for bad input, with the option or file it concerns as fields.

:data:`OPERATIONS` lists them with their inputs by role, which is what a batch manifest's columns and the CLI's
positional arguments are made from. docs/architecture.md says where a new operation or option goes.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..catalog import BUILTIN_SCENES
from ..errors import NormalkitError
from ..generate.options import GenerateOptions
from ..options import Options
from ._result import Result
from .maps import BlendOptions, CheckOptions, ConvertOptions, EncodeOptions, HeightOptions, MipsOptions
from .meshes import BakeOptions, InfoOptions, TangentsOptions
from .rendering import RenderOptions


@dataclass(frozen=True)
class Operation:
    """One operation: its name, options class, inputs by role, and where its function lives."""

    name: str
    options: type[Options]
    inputs: tuple[str, ...]  #: roles, in order: ("input",), ("high", "low", "cage") ...
    many: tuple[str, ...] = ()  #: roles that take several paths (a bake's high-poly meshes)
    optional: tuple[str, ...] = ()  #: roles that may be left out
    output: str | None = "file"  #: "file", "folder", "report" (an optional .json) or None (nothing written)
    batch: bool = True  #: a batch manifest can run it
    help: str = ""
    #: roles that also take built-in names, which are not files (render's ``scene``: "rocks-sphere" ...)
    names: tuple[tuple[str, tuple[str, ...]], ...] = ()

    def is_file(self, role: str, value: str) -> bool:
        """Whether ``value`` given for ``role`` names a file (not a built-in name of that role)."""
        return value not in dict(self.names).get(role, ())

    @property
    def function(self) -> Callable[..., Result]:
        module, _, name = _FUNCTIONS[self.name].partition(":")
        return getattr(importlib.import_module(f".{module}", __name__), name)

    def run(self, inputs: Mapping[str, Any], output: str | Path | None, options: Options | None = None,
            **kwargs: Any) -> Result:
        """Call the function with inputs by role (``{"input": "a.png"}``, ``{"high": [...], "low": ...}``)."""
        roles = {r: inputs[r] for r in self.inputs if inputs.get(r) not in (None, "", [], ())}
        if self.output is not None:
            kwargs["output"] = output
        try:
            return self.function(**roles, options=options or self.options(), **kwargs)
        except MemoryError:
            raise NormalkitError(f"{_described(roles)}: out of memory working on it (lower NORMALKIT_MAX_PIXELS to "
                                 "refuse such inputs up front)") from None


def _described(roles: Mapping[str, Any]) -> str:
    """The inputs, each with its size on disk: what an out-of-memory message names."""
    import os

    out = []
    for value in roles.values():
        for p in value if isinstance(value, (list, tuple)) else [value]:
            try:
                out.append(f"{p} ({os.path.getsize(p) / 1e6:.1f} MB)")
            except (OSError, TypeError):
                out.append(str(p))
    return ", ".join(out[:3]) + (" ..." if len(out) > 3 else "")


_FUNCTIONS = {"generate": "maps:generate", "convert": "maps:convert", "check": "maps:check",
              "blend": "maps:blend", "height": "maps:height", "mips": "maps:mips", "encode": "maps:encode",
              "tangents": "meshes:tangents", "info": "meshes:info", "bake": "meshes:bake", "render": "rendering:render"}

OPERATIONS: dict[str, Operation] = {op.name: op for op in (
    Operation("generate", GenerateOptions, ("input",), help="normal map from a colour or height image"),
    Operation("convert", ConvertOptions, ("input",), help="change convention, depth or format of a normal map"),
    Operation("check", CheckOptions, ("input",), output="report",
              help="measure a normal map and detect its green convention"),
    Operation("blend", BlendOptions, ("base", "detail"), help="blend a detail normal map onto a base"),
    Operation("height", HeightOptions, ("input",), help="integrate a normal map into a height map"),
    Operation("mips", MipsOptions, ("input",), output="folder", batch=False, help="write the mip chain of a map"),
    Operation("encode", EncodeOptions, ("input",), help="block-compress a normal map into DDS or KTX2"),
    Operation("tangents", TangentsOptions, ("input",), help="compute tangents and write glTF with TANGENT"),
    Operation("info", InfoOptions, ("input",), output=None, batch=False, help="what a mesh file holds"),
    Operation("bake", BakeOptions, ("high", "low", "cage"), many=("high",), optional=("cage",),
              help="bake a high-poly's normals into a low-poly's normal map"),
    Operation("render", RenderOptions, ("scene", "normal_map", "albedo"), optional=("normal_map", "albedo"),
              names=(("scene", BUILTIN_SCENES),), help="render a mesh file or a built-in scene"),
)}


def operation(name: str) -> Operation:
    from ..options import suggest

    op = OPERATIONS.get(name)
    if op is None:
        raise NormalkitError(f"command {name[:40]!r}: no such operation{suggest(name, list(OPERATIONS))} "
                             f"(expected one of {', '.join(OPERATIONS)})", option="command")
    return op


def __getattr__(name: str) -> Any:  # the functions, imported when first used
    if name in _FUNCTIONS:
        return OPERATIONS[name].function
    if name in ("height_for", "normals_for"):
        from . import maps

        return getattr(maps, name)
    raise AttributeError(f"module 'normalkit.ops' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)

__all__ = ["OPERATIONS", "BakeOptions", "BlendOptions", "CheckOptions", "ConvertOptions", "EncodeOptions",
           "GenerateOptions", "HeightOptions", "InfoOptions", "MipsOptions", "Operation", "Options", "RenderOptions",
           "Result", "TangentsOptions", "height_for", "normals_for", "operation", *_FUNCTIONS]
