"""What every command shares: option types that check ranges where they are parsed, output checks made
before any work, the translation of API names into option names, JSON that stays JSON, and the note
printed when numba compiles the kernels for the first time.

Every check raises :class:`~normalkit.errors.NormalkitError` (exit status 2) or ``argparse.ArgumentTypeError``
(argparse turns it into one line naming the option, also exit 2).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from ..errors import NormalkitError


# ---------------------------------------------------------------- option types
def number(*, lo: float | None = None, hi: float | None = None, lo_open: bool = False, hi_open: bool = False):
    """An argparse type: a finite float in [lo, hi] (open ends where asked)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        below = lo is not None and (v <= lo if lo_open else v < lo)
        above = hi is not None and (v >= hi if hi_open else v > hi)
        if below or above:
            left = "" if lo is None else ("(" if lo_open else "[") + f"{lo:g}"
            right = "" if hi is None else f"{hi:g}" + (")" if hi_open else "]")
            want = f"a number in {left or '(-inf'}, {right or 'inf)'}"
            raise argparse.ArgumentTypeError(f"expected {want}, got {text!r}")
        return v

    return parse


def whole(*, lo: int, hi: int):
    """An argparse type: a whole number from lo to hi."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"expected a whole number from {lo} to {hi}, got {text!r}")
        return v

    return parse


def vector(text: str, count: int, what: str) -> Any:
    """``count`` finite comma-separated numbers, or a NormalkitError naming ``what``."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise NormalkitError(f"{what}: expected {count} finite comma-separated numbers, got {text!r}")
    return values


# ---------------------------------------------------------------- parser that errs in one line
class Parser(argparse.ArgumentParser):
    """argparse with defaults in ``--help`` and usage errors as one line (exit status 2)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Examples kept as written (epilogs); each option's default after its help, where it has one."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if action.default not in (None, False, argparse.SUPPRESS) and "%(default)" not in text and \
                action.option_strings:
            text += " (default: %(default)s)"
        return text


# ---------------------------------------------------------------- messages in the CLI's words
#: API parameter names as the command line spells them. Messages from the library start with the
#: parameter name ("min_z: expected ..."); the CLI says the option instead.
OPTION_NAMES = {
    "strength": "--strength", "kernel": "--kernel", "edges": "--edges", "scales": "--scales/--detail",
    "min_z": "--min-z", "blur": "--blur", "source": "--source", "bits": "--bits", "y": "--y",
    "compression": "--compression", "size": "--size", "extrusion": "--extrusion", "max_distance": "--max-distance",
    "samples": "--samples", "padding": "--padding", "points": "--verify-points", "method": "--method",
    "uv_scale": "--uv-scale", "fov": "--fov", "ortho": "--ortho",
}
_PHRASES = {"overwrite=True": "--force", "max_pixels= or NORMALKIT_MAX_PIXELS": "NORMALKIT_MAX_PIXELS"}


def cli_message(message: str) -> str:
    """A library message with API names replaced by the options a user of the CLI types."""
    m = re.match(r"(\w+):", message)
    if m and m.group(1) in OPTION_NAMES:
        message = OPTION_NAMES[m.group(1)] + message[m.end(1):]
    for api, cli in _PHRASES.items():
        message = message.replace(api, cli)
    return message


@contextlib.contextmanager
def about(name: str) -> Iterator[None]:
    """Errors raised inside name ``name`` (an option or a file), unless they already do."""
    try:
        yield
    except NormalkitError as exc:
        text = str(exc)
        if name in text:
            raise
        raise NormalkitError(f"{name}: {cli_message(text)}") from None


# ---------------------------------------------------------------- outputs, checked before any work
def check_output(path: str | os.PathLike, *, suffixes: Iterable[str], force: bool, what: str = "-o") -> Path:
    """Refuse an output that cannot be written, before the work: its suffix, its folder, an existing file."""
    from ..io._atomic import check_writable

    p = Path(path)
    allowed = tuple(suffixes)
    if p.suffix.lower() not in allowed:
        raise NormalkitError(f"{what} {p}: cannot write suffix {p.suffix or '(none)'!r}; expected one of "
                             f"{', '.join(allowed)}")
    return check_writable(p, overwrite=force)


# ---------------------------------------------------------------- JSON
def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def dump_json(obj, out: IO[str]) -> None:
    """One JSON object on one line; NaN and infinities (not JSON) become null."""
    print(json.dumps(_finite(obj), allow_nan=False), file=out)


# ---------------------------------------------------------------- first run: numba compiles
def kernels_compiled(*dispatchers) -> bool:
    """Whether numba's on-disk cache holds any of these kernels: none means a first run (True when it cannot
    tell). Inlined helpers never get a cache entry of their own, so one entry is the sign, not all."""
    try:
        return any(os.path.exists(d._cache._cache_file._index_path) for d in dispatchers)
    except AttributeError:  # another numba layout: say nothing rather than guess
        return True


def note_compiling(err: IO[str], *dispatchers) -> None:
    """Say once, before a first run, that the kernels are being compiled (it takes up to a minute)."""
    if not kernels_compiled(*dispatchers):
        print("note: compiling normalkit's kernels for this machine (first run only; `normalkit compile` "
              "does it ahead)", file=err, flush=True)
