"""Jobs: one command of the CLI applied to named inputs, writing one output. Made from a manifest row or from a
folder batch, validated by the command's own parser before anything runs, and run by :func:`run_group` (on a
worker process, local or on a Dask cluster), which calls the CLI itself, so a job's output is byte for byte
what the same command writes when typed.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import NormalkitError

#: The commands a batch can run, and the manifest columns that name their inputs (in argument order).
INPUT_COLUMNS = {"generate": ("input",), "convert": ("input",), "check": ("input",), "tangents": ("input",),
                 "bake": ("high", "low", "cage")}
#: Options a job never takes from a manifest: the batch sets or owns them.
RESERVED = {"output", "force", "json", "help", "debug", "ext", "scheduler", "workers", "ledger", "resume",
            "retries"}


@dataclass(frozen=True)
class Job:
    """One command on its inputs; ``argv`` holds the options only (inputs and output are added when run)."""

    row: int  #: 1-based row in the manifest, or position in a folder batch
    command: str
    inputs: tuple[str, ...]  #: paths or URLs, in the command's argument order (bake: high..., "--low", low ...)
    output: str  #: path or URL
    argv: tuple[str, ...] = ()
    files: tuple[str, ...] = field(default=())  #: the input files (hashed for the ledger)

    @property
    def key(self) -> str:
        """What makes two jobs the same job: command, options and output (inputs are compared by content)."""
        blob = json.dumps([self.command, list(self.argv), list(self.inputs), self.output])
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
def _options(parser) -> dict[str, object]:
    """Manifest column name -> argparse action, for a command's parser (``min_z`` and ``min-z`` both work)."""
    out = {}
    for action in parser._actions:
        for opt in action.option_strings:
            if opt.startswith("--"):
                name = opt[2:].replace("-", "_")
                if name not in RESERVED:
                    out[name] = action
    return out


def _validate(parser, command: str, argv: list[str], where: str) -> None:
    """Parse ``argv`` with the command's own parser; its one-line complaint becomes a NormalkitError."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            parser.parse_args(argv)
    except SystemExit:
        message = err.getvalue().strip().splitlines()[-1] if err.getvalue().strip() else "invalid options"
        raise NormalkitError(f"{where}: {message.split('error: ', 1)[-1]}") from None


def _row_argv(options: dict, row: dict[str, str], command: str, where: str) -> list[str]:
    argv: list[str] = []
    for name, value in row.items():
        if value is None or str(value).strip() == "":
            continue
        action = options.get(name.replace("-", "_"))
        if action is None:
            raise NormalkitError(f"{where}: column {name!r} is no option of {command} "
                                 f"(its options: {', '.join(sorted(options))})")
        flag = action.option_strings[-1]
        if action.nargs == 0:  # a switch
            text = str(value).strip().lower()
            if text not in ("1", "0", "true", "false", "yes", "no"):
                raise NormalkitError(f"{where}: column {name!r}: expected true or false, got {value!r}")
            if text in ("1", "true", "yes"):
                argv.append(flag)
        else:
            argv += [flag, str(value).strip()]
    return argv


def job_from_row(row_no: int, row: dict[str, str], *, where: str) -> Job:
    """A Job from one manifest row: ``command``, its input columns, ``output``, and option columns."""
    from ..cli import command_parser

    here = f"{where}: row {row_no}"
    row = {k.strip(): ("" if v is None else str(v)) for k, v in row.items() if k is not None}
    command = row.pop("command", "").strip()
    if command not in INPUT_COLUMNS:
        raise NormalkitError(f"{here}: command {command!r}: expected one of {', '.join(INPUT_COLUMNS)}")
    output = row.pop("output", "").strip()
    if not output:
        raise NormalkitError(f"{here}: no output")
    sub = command_parser(command)
    named = {c: row.pop(c, "").strip() for c in INPUT_COLUMNS[command] if c in row}
    for other in {c for cols in INPUT_COLUMNS.values() for c in cols} - set(INPUT_COLUMNS[command]):
        if row.get(other, "").strip():
            raise NormalkitError(f"{here}: column {other!r} is not an input of {command}")
        row.pop(other, None)
    options = _options(sub)
    argv = _row_argv(options, row, command, here)
    if command == "bake":
        highs = [h for h in named.get("high", "").split(";") if h.strip()]
        if not highs or not named.get("low"):
            raise NormalkitError(f"{here}: a bake needs the columns high (paths separated by ;) and low")
        inputs = ("--high", *highs, "--low", named["low"]) + (("--cage", named["cage"]) if named.get("cage") else ())
        files = (*highs, named["low"]) + ((named["cage"],) if named.get("cage") else ())
    else:
        if not named.get("input"):
            raise NormalkitError(f"{here}: no input")
        inputs = files = (named["input"],)
    job = Job(row_no, command, tuple(inputs), output, tuple(argv), tuple(files))
    _validate(sub, command, [*job.inputs, "-o", output, *job.argv] if command != "check" else
              [*job.inputs, *job.argv], here)
    return job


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
            except json.JSONDecodeError as exc:
                raise NormalkitError(f"{p}: row {no}: not JSON ({exc.msg})") from None
            if not isinstance(obj, dict):
                raise NormalkitError(f"{p}: row {no}: expected a JSON object")
            rows.append((no, {k: "" if v is None else (str(v).lower() if isinstance(v, bool) else
                                                       ";".join(v) if isinstance(v, list) else str(v))
                              for k, v in obj.items()}))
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
    """Local paths for the job's inputs and output: URLs (s3://, gs://, ... through fsspec) are copied in and
    the output copied out under a temporary name, then moved into place."""
    import tempfile

    if not any(is_url(p) for p in (*job.files, job.output)):
        yield [local(p) if p in job.files else p for p in job.inputs], local(job.output)
        return
    import fsspec

    with tempfile.TemporaryDirectory(prefix="normalkit-job-") as tmp:
        mapping = {}
        for i, src in enumerate(job.files):
            dst = os.path.join(tmp, f"in{i}_{os.path.basename(src)}")
            if is_url(src):
                fsspec.open(src).fs.get(src, dst)
            else:
                dst = local(src)
            mapping[src] = dst
        out = os.path.join(tmp, "out_" + os.path.basename(job.output)) if is_url(job.output) else local(job.output)
        yield [mapping.get(p, p) for p in job.inputs], out
        if is_url(job.output):
            fs = fsspec.open(job.output).fs
            partial = job.output + ".partial"
            fs.put(out, partial)
            fs.mv(partial, job.output)


def run_job(job: Job) -> Result:
    """Run one job through the CLI; bad input is a "failed" result, never an exception."""
    from ..cli import main

    t0 = time.perf_counter()
    out, err = io.StringIO(), io.StringIO()
    try:
        digests = {f: sha256_file(f) for f in job.files}
    except OSError as exc:
        return Result(job.key, job.row, job.output, "failed", f"{exc.filename or job.files}: {exc.strerror}")
    with _staged(job) as (inputs, output):
        if job.command == "check":
            code = main(["check", *inputs, *job.argv, "--json"], stdout=out, stderr=err)
            if code == 0:
                from ..io._atomic import atomic_path

                with atomic_path(output, overwrite=True) as tmp:
                    tmp.write_text(out.getvalue())
        else:  # the batch checked before it started that no output existed unless --force: replace our own
            code = main([job.command, *inputs, "-o", output, *job.argv, "--force"], stdout=out, stderr=err)
    if code >= 128:  # the job was interrupted (Ctrl-C reaches every process): no result, nothing left behind
        raise KeyboardInterrupt
    lines = [ln for ln in err.getvalue().splitlines() if "error" in ln] or err.getvalue().splitlines()[-1:]
    message = lines[-1].split("error: ", 1)[-1] if lines else ""
    status = "done" if code == 0 else "failed" if code in (1, 2) else "crashed"
    return Result(job.key, job.row, job.output, status, "" if code == 0 else message,
                  sha256_file(job.output) if code == 0 else "", digests, round(time.perf_counter() - t0, 4))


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
