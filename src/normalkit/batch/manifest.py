"""Manifests: a CSV or JSON Lines file of jobs, each row checked (its command, its inputs by role, its options by
the declarations) before anything runs."""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import NormalkitError
from .jobs import Job


def batch_operations() -> dict[str, Any]:
    from ..ops import OPERATIONS

    return {name: op for name, op in OPERATIONS.items() if op.batch}


def check_path(text: str, what: str, here: str) -> str:
    """A path or URL of a manifest row: printable, and a URL's filesystem one that fsspec has a driver for."""
    if not text.isprintable():
        raise NormalkitError(f"{here}: {what}: holds a control character (a NUL byte?)", option=what)
    if len(text) > 4096:
        raise NormalkitError(f"{here}: {what}: a path of {len(text)} characters", option=what)
    from .storage import is_url

    if is_url(text):
        scheme = text.split("://", 1)[0]
        try:
            import fsspec

            fsspec.get_filesystem_class(scheme)
        except ImportError as exc:
            raise NormalkitError(f"{here}: {what} {text[:80]}: the {scheme}:// filesystem needs a package that is "
                                 f"not installed ({str(exc).splitlines()[0][:120]})", option=what) from None
        except ValueError:
            raise NormalkitError(f"{here}: {what} {text[:80]}: no filesystem knows the {scheme!r} scheme",
                                 option=what) from None
    return text


def job_from_row(row_no: int, row: Mapping[str, Any], *, where: str) -> Job:
    """A Job from one manifest row: ``command``, its input columns (the operation's roles), ``output``, and
    option columns by name, checked by the options' declarations."""
    here = f"{where}: row {row_no}"
    ops = batch_operations()
    row = {str(k).strip(): ("" if v is None else v) for k, v in row.items() if k is not None}
    command = str(row.pop("command", "")).strip()
    if command not in ops:
        from ..options import suggest

        raise NormalkitError(f"{here}: command {command[:40]!r}: expected one of {', '.join(ops)}"
                             f"{suggest(command, list(ops))}", option="command")
    op = ops[command]
    # one manifest mixes commands: an empty cell of a column that is not this command's says nothing
    mine = {n for name in op.options.names() for n in (name, name.replace("_", "-"))} | set(op.inputs)
    row = {k: v for k, v in row.items() if k in mine or k == "output" or not _empty(v)}
    output = str(row.pop("output", "")).strip()
    if not output:
        raise NormalkitError(f"{here}: no output", option="output")
    check_path(output, "output", here)
    if output.endswith(("/", os.sep)) or os.path.isdir(output):
        raise NormalkitError(f"{here}: output {output[:80]}: is a folder; a manifest row writes one file "
                             "(a folder batch: normalkit generate 'in/*.png' -o out/)", option="output")
    named = {r: row.pop(r, "") for r in op.inputs}
    for other in {r for o in ops.values() for r in o.inputs} - set(op.inputs):
        if str(row.get(other, "")).strip():
            raise NormalkitError(f"{here}: column {other!r} is not an input of {command}", option=other)
        row.pop(other, None)
    inputs: dict[str, Any] = {}
    for role, value in named.items():
        paths = value if isinstance(value, list) else [p for p in str(value).split(";") if p.strip()] \
            if role in op.many else [str(value)] if str(value).strip() else []
        paths = [check_path(str(p).strip(), role, here) for p in paths]
        if not paths and role not in op.optional:
            raise NormalkitError(f"{here}: no {role}" + (" (paths separated by ;)" if role in op.many else ""),
                                 option=role)
        if paths:
            inputs[role] = paths if role in op.many else paths[0]
    options = op.options.from_mapping(row, where=here)
    return Job.make(row_no, command, inputs, output, options)


def _empty(value: Any) -> bool:
    return value is None or (isinstance(value, str) and not value.strip()) or value in ([], ())


def read_manifest(path: str | os.PathLike) -> list[Job]:
    """Every job of a CSV or JSON Lines manifest, or a NormalkitError naming the first bad row (nothing runs)."""
    p = Path(path)
    if not p.is_file():
        raise NormalkitError(f"{p}: no such file")
    text = p.read_text(encoding="utf-8-sig", errors="replace")  # a BOM (as Excel writes CSV) is no column
    rows: list[tuple[int, dict]] = []
    if p.suffix.lower() in (".jsonl", ".ndjson", ".json"):
        for no, line in enumerate(text.splitlines(), 1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except (json.JSONDecodeError, RecursionError) as exc:
                raise NormalkitError(f"{p}: row {no}: not JSON ({getattr(exc, 'msg', 'nested too deep')})") from None
            if not isinstance(obj, dict):
                raise NormalkitError(f"{p}: row {no}: expected a JSON object")
            rows.append((no, obj))
    elif p.suffix.lower() == ".csv":
        reader = csv.DictReader(io.StringIO(text))
        if not reader.fieldnames or "command" not in [f.strip() for f in reader.fieldnames]:
            raise NormalkitError(f"{p}: the first line must name the columns, among them 'command'")
        no = 1
        try:
            for no, row in enumerate(reader, 2):
                if None in row:
                    raise NormalkitError(f"{p}: row {no}: more values than columns")
                rows.append((no, row))
        except csv.Error as exc:  # a cell over the csv module's field limit, a NUL byte in older Pythons ...
            raise NormalkitError(f"{p}: row {no + 1}: {exc}") from None
    else:
        raise NormalkitError(f"{p}: expected a .csv or .jsonl manifest")
    if not rows:
        raise NormalkitError(f"{p}: holds no jobs")
    jobs = [job_from_row(no, row, where=str(p)) for no, row in rows]
    seen: dict[str, int] = {}
    for j in jobs:  # the same file by another spelling (X/./a.png, sub/../a.png) is the same output
        from .storage import is_url, local

        same = j.output if is_url(j.output) else os.path.realpath(local(j.output))
        if same in seen:
            raise NormalkitError(f"{p}: row {j.row}: output {j.output} is also written by row {seen[same]}")
        seen[same] = j.row
    from .driver import waves

    waves(jobs, where=str(p))  # a circle of rows that need each other's outputs is refused here
    return jobs


