"""Jobs: one operation (:mod:`normalkit.ops`) applied to named inputs, writing one output. Made from a manifest
row or from a folder batch, its options checked by their declarations (:meth:`Options.from_mapping`) before
anything runs, and run by :func:`run_group` on a worker process (local or on a Dask cluster), which calls the
operation itself: a job's output is byte for byte what the same command writes when typed.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import NormalkitError
from ..options import Options


def _frozen(value: Any) -> Any:
    return tuple(_frozen(v) for v in value) if isinstance(value, (list, tuple)) else value


def _json(value: Any) -> Any:
    return [_json(v) for v in value] if isinstance(value, tuple) else value


@dataclass(frozen=True)
class Job:
    """One operation on its inputs: what a worker needs, all of it JSON-safe (no argv, no parser)."""

    row: int  #: 1-based row in the manifest, or position in a folder batch
    command: str  #: the operation's name
    inputs: tuple[tuple[str, Any], ...]  #: (role, path or paths) in the operation's order: ("input", "a.png")
    output: str  #: path or URL
    options: tuple[tuple[str, Any], ...] = ()  #: the options that differ from their defaults, as JSON values
    files: tuple[str, ...] = field(default=())  #: the input files (hashed for the ledger)

    @classmethod
    def make(cls, row: int, command: str, inputs: Mapping[str, Any], output: str,
             options: Options | Mapping[str, Any] | None = None) -> Job:
        values = options.changed() if isinstance(options, Options) else dict(options or {})
        roles = tuple((r, _frozen(p)) for r, p in inputs.items() if p not in (None, "", [], ()))
        files = tuple(f for _, p in roles for f in (p if isinstance(p, tuple) else (p,)))
        return cls(row, command, roles, output, tuple((k, _frozen(v)) for k, v in values.items()), files)

    @property
    def option_values(self) -> dict[str, Any]:
        """The options as JSON values (what the ledger records and the worker reads)."""
        return {k: _json(v) for k, v in self.options}

    @property
    def key(self) -> str:
        """What makes two jobs the same job: operation, options and output (inputs are compared by content)."""
        blob = json.dumps([self.command, self.option_values, [[r, _json(p)] for r, p in self.inputs], self.output])
        return hashlib.sha256(blob.encode()).hexdigest()[:24]


@dataclass
class Result:
    key: str
    row: int
    output: str
    status: str  #: "done", "failed" (bad input: exit 2) or "crashed" (an internal error)
    error: str = ""
    output_sha256: str = ""
    input_sha256: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0


# ---------------------------------------------------------------- making jobs
def batch_operations() -> dict[str, Any]:
    from ..ops import OPERATIONS

    return {name: op for name, op in OPERATIONS.items() if op.batch}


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
    output = str(row.pop("output", "")).strip()
    if not output:
        raise NormalkitError(f"{here}: no output", option="output")
    named = {r: row.pop(r, "") for r in op.inputs}
    for other in {r for o in ops.values() for r in o.inputs} - set(op.inputs):
        if str(row.get(other, "")).strip():
            raise NormalkitError(f"{here}: column {other!r} is not an input of {command}", option=other)
        row.pop(other, None)
    inputs: dict[str, Any] = {}
    for role, value in named.items():
        paths = value if isinstance(value, list) else [p for p in str(value).split(";") if p.strip()] \
            if role in op.many else [str(value)] if str(value).strip() else []
        paths = [str(p).strip() for p in paths]
        if not paths and role not in op.optional:
            raise NormalkitError(f"{here}: no {role}" + (" (paths separated by ;)" if role in op.many else ""),
                                 option=role)
        if paths:
            inputs[role] = paths if role in op.many else paths[0]
    options = op.options.from_mapping(row, where=here)
    return Job.make(row_no, command, inputs, output, options)


def read_manifest(path: str | os.PathLike) -> list[Job]:
    """Every job of a CSV or JSON Lines manifest, or a NormalkitError naming the first bad row (nothing runs)."""
    p = Path(path)
    if not p.is_file():
        raise NormalkitError(f"{p}: no such file")
    text = p.read_text(encoding="utf-8", errors="replace")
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
        for no, row in enumerate(reader, 2):
            if None in row:
                raise NormalkitError(f"{p}: row {no}: more values than columns")
            rows.append((no, row))
    else:
        raise NormalkitError(f"{p}: expected a .csv or .jsonl manifest")
    if not rows:
        raise NormalkitError(f"{p}: holds no jobs")
    jobs = [job_from_row(no, row, where=str(p)) for no, row in rows]
    seen: dict[str, int] = {}
    for j in jobs:
        if j.output in seen:
            raise NormalkitError(f"{p}: row {j.row}: output {j.output} is also written by row {seen[j.output]}")
        seen[j.output] = j.row
    return jobs


# ---------------------------------------------------------------- running jobs (on a worker)
def sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with _open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def is_url(path: str) -> bool:
    return "://" in path and not path.startswith("file://")


def local(path: str) -> str:
    return path[len("file://"):] if path.startswith("file://") else path


def _open(path: str, mode: str):
    if is_url(path):
        import fsspec

        return fsspec.open(path, mode).open()
    return open(local(path), mode)


@contextlib.contextmanager
def _staged(job: Job):
    """Local paths for the job's inputs (by role) and output: URLs (s3://, gs://, ... through fsspec) are copied
    in and the output copied out under a temporary name, then moved into place."""
    import tempfile

    def mapped(value: Any, where: dict[str, str]) -> Any:
        return [where.get(p, p) for p in value] if isinstance(value, tuple) else where.get(value, value)

    if not any(is_url(p) for p in (*job.files, job.output)):
        plain = {f: local(f) for f in job.files}
        yield {r: mapped(p, plain) for r, p in job.inputs}, local(job.output)
        return
    import fsspec

    with tempfile.TemporaryDirectory(prefix="normalkit-job-") as tmp:
        where = {}
        for i, src in enumerate(job.files):
            dst = os.path.join(tmp, f"in{i}_{os.path.basename(src)}")
            if is_url(src):
                fsspec.open(src).fs.get(src, dst)
            else:
                dst = local(src)
            where[src] = dst
        out = os.path.join(tmp, "out_" + os.path.basename(job.output)) if is_url(job.output) else local(job.output)
        yield {r: mapped(p, where) for r, p in job.inputs}, out
        if is_url(job.output):
            fs = fsspec.open(job.output).fs
            partial = job.output + ".partial"
            fs.put(out, partial)
            fs.mv(partial, job.output)


def run_job(job: Job) -> Result:
    """Run one job by calling its operation; bad input is a "failed" result (the error's message, as data),
    an internal error a "crashed" one, never an exception (an interrupt stops the worker's group)."""
    from ..ops import OPERATIONS

    t0 = time.perf_counter()

    def end(status: str, error: str = "", digest: str = "") -> Result:
        return Result(job.key, job.row, job.output, status, error, digest, digests, round(time.perf_counter() - t0, 4))

    digests: dict[str, str] = {}
    try:
        digests = {f: sha256_file(f) for f in job.files}
    except OSError as exc:
        return end("failed", f"{exc.filename or job.files}: {exc.strerror}")
    op = OPERATIONS[job.command]
    try:
        options = op.options.from_mapping(job.option_values)
        with _staged(job) as (inputs, output):
            # the batch checked before it started that no output existed unless --force: replace our own
            result = op.run(inputs, output, options, overwrite=True)
    except NormalkitError as exc:
        return end("failed", str(exc))
    except OSError as exc:
        return end("failed", f"{exc.filename or job.output}: {exc.strerror or exc}")
    except MemoryError:
        return end("failed", "out of memory (lower NORMALKIT_MAX_PIXELS to refuse such inputs up front)")
    except Exception as exc:  # a bug: the batch goes on, the job is listed as crashed
        return end("crashed", f"internal error: {type(exc).__name__}: {exc}"[:300])
    digest = sha256_file(job.output)
    return end("failed", result.failed, digest) if result.failed else end("done", "", digest)


def run_group(jobs: list[Job], threads: int | None = None) -> list[Result]:
    """Run a group of small jobs in one task (the scheduler's cost is paid once), with the kernels' threads
    set to what this worker offers."""
    if threads is None:
        threads = _worker_threads()
    if threads:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    return [run_job(j) for j in jobs]


def _worker_threads() -> int | None:
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        return None
