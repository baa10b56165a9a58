"""GLSL programs from package files: ``#include "x.glsl"`` resolved, feature defines injected, cached."""

from __future__ import annotations

import re
from functools import cache
from importlib import resources

_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.M)


@cache
def shader_source(name: str) -> str:
    """The text of ``shaders/NAME`` with includes expanded (each file once)."""
    return _expand(name, set())


def _expand(name: str, seen: set[str]) -> str:
    if name in seen:
        return ""
    seen.add(name)
    text = resources.files("normalkit.render").joinpath("shaders").joinpath(name).read_text()
    return _INCLUDE.sub(lambda m: _expand(m.group(1), seen), text)


def with_defines(source: str, defines: tuple[str, ...]) -> str:
    """Insert ``#define`` lines right after the ``#version`` line."""
    lines = source.split("\n")
    at = next(i for i, line in enumerate(lines) if line.startswith("#version")) + 1
    return "\n".join(lines[:at] + [f"#define {d}" for d in defines] + lines[at:])


class ProgramCache:
    """Compiled programs of one context, by (vertex file, fragment file, sorted defines)."""

    def __init__(self, ctx):
        self.ctx = ctx
        self._programs: dict[tuple, object] = {}

    def get(self, vert: str, frag: str, defines: tuple[str, ...] = ()):
        key = (vert, frag, tuple(sorted(defines)))
        if key not in self._programs:
            self._programs[key] = self.ctx.program(
                vertex_shader=with_defines(shader_source(vert), key[2]),
                fragment_shader=with_defines(shader_source(frag), key[2]))
        return self._programs[key]
