"""Running one command over many files: parallel processes, a progress bar, failures listed at the end."""

from __future__ import annotations

import glob
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, wait
from pathlib import Path
from typing import IO

from .errors import NormalkitError

#: exit status of a batch in which some files failed on bad input (the others are written)
PARTIAL = 1
#: exit status of an internal error (a bug, not bad input): also a batch in which a job crashed
INTERNAL = 70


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


def plan_outputs(inputs: Sequence[Path], folder: Path, *, name: str, suffix: str,
                 force: bool) -> list[tuple[Path, Path]]:
    """(input, output) pairs in ``folder``: output ``name.format(stem=...) + suffix``; checked before any work:
    no two inputs may write the same file, none may overwrite its input, none may exist without ``force``."""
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
    existing = [str(dst) for _, dst in pairs if dst.exists()]
    if existing and not force:
        more = f" and {len(existing) - 3} more" if len(existing) > 3 else ""
        raise NormalkitError(f"{', '.join(existing[:3])}{more}: already exist (use --force to replace them)")
    return pairs


def _worker_init() -> None:
    from .cli import install_signal_handlers

    install_signal_handlers()


def _reason(src: Path, exc: BaseException) -> str:
    """One line for a failed file, naming it once."""
    text = str(exc) if isinstance(exc, NormalkitError) else f"{type(exc).__name__}: {exc}"
    if isinstance(exc, OSError) and exc.strerror:
        text = f"{exc.filename or src}: {exc.strerror}"
    return text if text.startswith(str(src)) else f"{src}: {text}"


def run_batch(
    job: Callable[[Path, Path], object],
    pairs: Sequence[tuple[Path, Path]],
    *,
    stderr: IO[str],
    workers: int | None = None,
) -> int:
    """Run ``job(input, output)`` for every pair in worker processes; return the exit status.

    A failing file does not stop the others; failures are listed at the end in input order, one line
    each. Status: 0 all written, :data:`PARTIAL` some failed on bad input, :data:`INTERNAL` a job crashed.
    On Ctrl-C or SIGTERM the jobs not yet started are cancelled; the running ones finish or clean up.
    """
    from tqdm import tqdm

    failures: dict[int, str] = {}
    crashed = False
    workers = workers or min(len(pairs), os.cpu_count() or 1)
    # spawn, not fork: numba's thread pool in the parent does not survive a fork
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init)
    try:
        futures = {pool.submit(job, src, dst): i for i, (src, dst) in enumerate(pairs)}
        with tqdm(total=len(futures), file=stderr, unit="file", disable=None) as bar:
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when="FIRST_COMPLETED")
                for fut in done:
                    exc = fut.exception()
                    if exc is not None:
                        i = futures[fut]
                        failures[i] = _reason(pairs[i][0], exc)
                        crashed |= not isinstance(exc, (NormalkitError, OSError, MemoryError))
                    bar.update(1)
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    if failures:
        print(f"{len(failures)} of {len(pairs)} file(s) failed:", file=stderr)
        for i in sorted(failures):
            print(f"  {failures[i]}", file=stderr)
    return INTERNAL if crashed else PARTIAL if failures else 0
