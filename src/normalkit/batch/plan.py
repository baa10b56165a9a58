"""Folder batches: inputs from paths or glob patterns, outputs named in a folder, checked before any job."""

from __future__ import annotations

import glob
import os
from collections.abc import Sequence
from pathlib import Path

from ..errors import NormalkitError


def expand_inputs(patterns: Sequence[str]) -> list[Path]:
    """Existing paths as given; anything else is treated as a glob pattern (for shells that do not)."""
    out: list[Path] = []
    for pat in patterns:
        if Path(pat).exists() or not any(c in pat for c in "*?["):
            out.append(Path(pat))
        else:
            matches = sorted(glob.glob(pat))
            if not matches:
                raise NormalkitError(f"{pat}: no files match this pattern")
            out.extend(Path(m) for m in matches)
    return out


def is_folder_output(output: str, inputs: Sequence[Path]) -> bool:
    """``-o`` names a folder when it ends with a slash, already is one, or several inputs are given."""
    return output.endswith(("/", os.sep)) or Path(output).is_dir() or len(inputs) > 1


def plan_outputs(inputs: Sequence[Path], folder: Path, *, name: str, suffix: str) -> list[tuple[Path, Path]]:
    """(input, output) pairs in ``folder``: output ``name.format(stem=...) + suffix``; checked before any work:
    no two inputs may write the same file and none may overwrite its input (existing outputs: see run_jobs)."""
    if folder.exists() and not folder.is_dir():
        raise NormalkitError(f"-o {folder}: exists and is not a folder")
    pairs = [(p, folder / f"{name.format(stem=p.stem)}{suffix}") for p in inputs]
    seen: dict[Path, Path] = {}
    for src, dst in pairs:
        if dst in seen:
            raise NormalkitError(f"{src} and {seen[dst]} would both be written to {dst}")
        seen[dst] = src
        if dst.exists() and src.exists() and os.path.samefile(src, dst):
            raise NormalkitError(f"{dst}: is the input {src}; write into another folder")
    return pairs
