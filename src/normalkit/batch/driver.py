"""The batch driver: check every output, skip what the ledger says is done, group small jobs, run the groups on
an executor, record each result in the ledger as it arrives, show progress, and list the failures."""

from __future__ import annotations

import glob
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO

from ..errors import INTERNAL, PARTIAL, NormalkitError
from .jobs import Job, Result
from .ledger import Ledger, _exists
from .storage import is_url, local

__all__ = ["INTERNAL", "PARTIAL", "default_ledger", "group_jobs", "run_jobs"]
#: The scheduler's cost of one task, measured on 127.0.0.1 (benchmarks/batch.py: 1.6 ms on 2 busy cores).
TASK_COST = 0.002
#: A task should carry at least this much work so that the scheduler's cost per task stays under 5 % of it.
MIN_TASK_SECONDS = 20 * TASK_COST
#: Rough cost of a job per input byte, for grouping: 0.1 s per MB (generate here: 128 ms for a smooth 2048² height
#: PNG of 0.73 MB; a photo of the same size is 2-3 times larger and no slower).
SECONDS_PER_BYTE = 0.1 / 1e6


def estimate_seconds(job: Job) -> float:
    if job.command in ("bake", "tangents"):
        return float("inf")  # heavy: one to a task, with the worker's threads
    try:
        size = sum(os.path.getsize(local(f)) for f in job.files if not is_url(f))
    except OSError:
        size = 0
    return max(size * SECONDS_PER_BYTE, 0.002)


def min_task_seconds(workers: int) -> float:
    """Work a task should carry: 20x the scheduler's cost of a task for the task itself (5 %), and enough that
    all workers together keep the one scheduler at most a quarter busy (workers x cost / task <= 25 %)."""
    return max(MIN_TASK_SECONDS, 4 * max(1, workers) * TASK_COST)


def group_jobs(jobs: Sequence[Job], *, workers: int) -> list[list[Job]]:
    """Consecutive jobs in groups of at least :func:`min_task_seconds` of estimated work, but never so few
    groups that a worker would sit idle (at least 4 per worker while there are jobs enough)."""
    target = min_task_seconds(workers)
    cap = max(1, len(jobs) // (4 * max(1, workers)))
    groups: list[list[Job]] = []
    current: list[Job] = []
    work = 0.0
    for job in jobs:
        cost = estimate_seconds(job)
        if current and (cost == float("inf") or work >= target or len(current) >= cap):
            groups.append(current)
            current, work = [], 0.0
        current.append(job)
        work += cost
    if current:
        groups.append(current)
    return groups


def _real(path: str) -> str:
    return path if is_url(path) else os.path.realpath(local(path))


def waves(jobs: Sequence[Job], *, where: str = "batch") -> list[list[Job]]:
    """The jobs in waves: a job whose input is another job's output runs in a later wave than that job (a
    manifest row that converts what an earlier row generates). A circle of such rows is refused, naming them."""
    writer = {_real(j.output): j for j in jobs}
    needs = {j.key: [writer[f] for f in map(_real, j.files) if f in writer and writer[f] is not j] for j in jobs}
    level: dict[str, int] = {}

    def depth(j: Job, path: tuple[int, ...]) -> int:
        if j.key in level:
            return level[j.key]
        if j.row in path:
            rows = " -> ".join(f"row {r}" for r in (*path[path.index(j.row):], j.row))
            raise NormalkitError(f"{where}: {rows}: each needs the output of the next; no row can run first")
        level[j.key] = d = max((depth(d, (*path, j.row)) + 1 for d in needs[j.key]), default=0)
        return d

    for j in jobs:
        depth(j, ())
    out: list[list[Job]] = [[] for _ in range(max(level.values(), default=-1) + 1)]
    for j in jobs:
        out[level[j.key]].append(j)
    return out


def _unmade(job: Job, failed: dict[str, Result]) -> Result | None:
    """A "failed" result for a job whose input another job of the batch should have written but did not."""
    for f in job.files:
        r = failed.get(_real(f))
        if r is not None:
            return Result(job.key, job.row, job.output, "failed", f"{f}: not made (row {r.row} failed)")
    return None


def default_ledger(jobs: Sequence[Job], manifest: str | None = None) -> Path:
    """Beside the outputs: in their common folder (or beside the manifest when they are URLs)."""
    folders = [os.path.dirname(os.path.abspath(local(j.output))) for j in jobs if not is_url(j.output)]
    if folders and len(folders) == len(jobs):
        return Path(os.path.commonpath(folders)) / ".normalkit-ledger.jsonl"
    if manifest:
        return Path(manifest).with_suffix(".ledger.jsonl")
    raise NormalkitError("--ledger: the outputs are URLs; say where the ledger goes")


def _remove_stale_temporaries(jobs: Sequence[Job]) -> None:
    """Temporary files of the atomic writer (``.<stem>.XXXX<suffix>`` beside an output) that a killed worker
    left: once the batch is over, none of them belongs to a running job."""
    for job in jobs:
        if is_url(job.output):
            continue
        out = Path(local(job.output))
        for stale in glob.glob(str(out.parent / f".{glob.escape(out.stem)}.*{glob.escape(out.suffix)}")):
            Path(stale).unlink(missing_ok=True)


class _Progress:
    """One bar on a terminal (files, failures, rate, ETA); plain lines every 10 % or 10 s otherwise."""

    def __init__(self, total: int, err: IO[str]):
        self.total, self.err, self.done, self.failed = total, err, 0, 0
        self.t0 = self.last = time.perf_counter()
        self.bar = None
        if total and hasattr(err, "isatty") and err.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, file=err, unit="job", dynamic_ncols=True)

    def update(self, results: list[Result]) -> None:
        self.done += len(results)
        self.failed += sum(r.status != "done" for r in results)
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(len(results))
            return
        now = time.perf_counter()
        if self.done == self.total or now - self.last >= 10 or self.done * 10 // self.total > \
                (self.done - len(results)) * 10 // self.total:
            self.last = now
            rate = self.done / max(now - self.t0, 1e-9)
            eta = (self.total - self.done) / rate if rate else float("inf")
            print(f"{self.done}/{self.total} jobs, {self.failed} failed, {rate:.1f} jobs/s, ETA {eta:.0f} s",
                  file=self.err, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_ledger(ledger: Ledger, jobs: Sequence[Job], manifest: str | None) -> None:
    """The ledger may not be an input, an output or the manifest (it would be appended to)."""
    mine = os.path.realpath(ledger.path)
    others = {os.path.realpath(local(p)): what for j in jobs for p, what in
              [*((f, "an input") for f in j.files), (j.output, "an output")] if not is_url(p)}
    if manifest is not None:
        others[os.path.realpath(manifest)] = "the manifest"
    if mine in others:
        raise NormalkitError(f"--ledger {ledger.path}: is {others[mine]} of this batch; name another file",
                             option="ledger")


def run_jobs(jobs: Sequence[Job], *, executor, ledger: Ledger | None = None, resume: bool = False,
             force: bool = False, retries: int = 0, stderr: IO[str] | None = None, rows: bool = True,
             manifest: str | None = None) -> int:
    """Run ``jobs`` on ``executor`` (or on what calling it returns, made only when a job is left to do: a
    resume with nothing left starts no cluster); returns the exit status (0, PARTIAL or INTERNAL).

    Every output is checked first: none may exist unless ``force`` (or, with ``resume``, its job is done in
    the ledger and its inputs are unchanged, and then it is skipped). Failures are listed in job order, by
    manifest row when ``rows``."""
    err = stderr or sys.stderr
    if ledger is not None:
        _check_ledger(ledger, jobs, manifest)
        if ledger.skipped:
            print(f"note: ledger {ledger.path}: {ledger.skipped} line(s) that are not records were skipped",
                  file=err)
    todo = [j for j in jobs if not (resume and ledger is not None and ledger.is_done(j))]
    skipped = len(jobs) - len(todo)
    # with --resume, an output this batch wrote before may be redone: one the ledger records, and, once the batch
    # has a ledger, one whose line a crash or a second interrupt kept from being written
    resumed = resume and ledger is not None and (bool(ledger.records) or ledger.path.exists())
    existing = [] if resumed else [j.output for j in todo if _exists(j.output)]
    if existing and not force:
        more = f" and {len(existing) - 3} more" if len(existing) > 3 else ""
        raise NormalkitError(f"{', '.join(existing[:3])}{more}: already exist" +
                             (" and are not done in the ledger" if resume else "") + " (use --force to replace them)")
    if not todo:
        print(f"0 job(s) to run, {skipped} already done", file=err, flush=True)
        if ledger is not None:
            ledger.close()
        return 0
    if callable(executor) and not hasattr(executor, "results"):
        executor = executor()  # a scheduler that is not there stops the batch here: nothing made yet
    if ledger is not None:
        try:
            ledger.open()  # before the work: a ledger that cannot be written stops here
        except BaseException:
            executor.close(cancel=True)
            raise
    for j in todo:
        if not is_url(j.output):
            Path(local(j.output)).parent.mkdir(parents=True, exist_ok=True)
    workers = getattr(executor, "workers", 0) or 2
    stages = waves(todo)
    print(f"{len(todo)} job(s) on {executor.name}" + (f", {skipped} already done" if skipped else "") +
          (f" in {len(stages)} waves (rows that read other rows' outputs wait for them)" if len(stages) > 1 else "")
          + (f"; dashboard {executor.dashboard}" if executor.dashboard else ""), file=err, flush=True)
    by_key = {j.key: j for j in todo}
    failures: list[Result] = []
    unmade: dict[str, Result] = {}  # output -> the failed result of the job that should have written it
    finished = 0
    progress = _Progress(len(todo), err)
    interrupted = True

    def take(results: list[Result]) -> None:
        nonlocal finished
        for r in results:
            if ledger is not None:
                ledger.record(by_key[r.key], r)
            finished += 1
            if r.status != "done":
                failures.append(r)
                unmade[_real(r.output)] = r
        progress.update(results)

    try:
        for stage in stages:
            ready = []
            for j in stage:
                gone = _unmade(j, unmade)
                if gone is None:
                    ready.append(j)
                else:
                    take([gone])
            for results in executor.results(group_jobs(ready, workers=workers), retries=retries):
                take(results)
        interrupted = False
    except KeyboardInterrupt as first:  # Ctrl-C or SIGTERM: record what the running jobs finish, then stop
        exc: BaseException = first
        running = executor.running()
        print(f"\ninterrupted: waiting for {running} running job(s) to finish and be recorded; the queued ones "
              "are dropped (interrupt again to stop them at once)", file=err, flush=True)
        try:
            for results in executor.drain():
                take(results)
        except KeyboardInterrupt as again:
            executor.close(cancel=True, kill=True)
            exc = again
        print(f"interrupted: {finished} of {len(todo)} job(s) finished and are in the ledger"
              + (f" {ledger.path}" if ledger is not None else "") + f"; {len(todo) - finished} not done. "
              "`--resume` runs what is left (and redoes a job whose output exists but is not in the ledger)",
              file=err, flush=True)
        exc.reported = True  # type: ignore[attr-defined]  # main() says nothing more
        raise exc from None
    finally:
        progress.close()
        executor.close(cancel=interrupted)
        if ledger is not None:
            ledger.close()
        _remove_stale_temporaries(todo)
    if failures:
        print(f"{len(failures)} of {len(todo)} job(s) failed:", file=err)
        for r in sorted(failures, key=lambda r: r.row):
            text = r.error if r.error.startswith(str(by_key[r.key].files[0])) else \
                f"{by_key[r.key].files[0]}: {r.error}"
            print(f"  row {r.row}: {text}" if rows else f"  {text}", file=err)
    return INTERNAL if any(r.status == "crashed" for r in failures) else PARTIAL if failures else 0
