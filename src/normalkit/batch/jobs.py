"""Jobs: one operation (:mod:`normalkit.ops`) applied to named inputs, writing one output. Made from a manifest
row (:mod:`.manifest`) or from a folder batch, and run by :func:`run_group` on a worker process (local or on a
Dask cluster), which calls the operation itself: a job's output is byte for byte what the same command writes
when typed. :mod:`.storage` stages URLs to local files and hashes them.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import NormalkitError
from ..options import Options
from .storage import sha256_file, staged

__all__ = ["Job", "Result", "run_group", "run_job"]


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
        from ..ops import OPERATIONS

        values = options.changed() if isinstance(options, Options) else dict(options or {})
        roles = tuple((r, _frozen(p)) for r, p in inputs.items() if p not in (None, "", [], ()))
        op = OPERATIONS.get(command)  # a built-in name (render's "rocks-sphere") is no file to hash
        files = tuple(f for r, p in roles for f in (p if isinstance(p, tuple) else (p,))
                      if op is None or op.is_file(r, f))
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


# ---------------------------------------------------------------- running jobs (on a worker)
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
        with staged(job) as (inputs, output):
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
        from .._native import set_threads  # for this thread's kernel calls

        set_threads(max(1, threads))
    return [run_job(j) for j in jobs]


def _worker_threads() -> int | None:
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        return None
