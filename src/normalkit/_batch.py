"""Running one command over many files: parallel processes, a progress bar, failures listed at the end."""

from __future__ import annotations

import glob
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import IO

from .errors import NormalkitError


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


def run_batch(
    job: Callable[[Path, Path], object],
    pairs: Sequence[tuple[Path, Path]],
    *,
    stderr: IO[str],
    workers: int | None = None,
) -> int:
    """Run ``job(input, output)`` for every pair in worker processes; return the number of failures.

    A failing file does not stop the others; each failure is listed (file and reason) at the end.
    """
    from tqdm import tqdm

    failures: list[tuple[Path, str]] = []
    workers = workers or min(len(pairs), os.cpu_count() or 1)
    # spawn, not fork: numba's thread pool in the parent does not survive a fork
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(job, src, dst): src for src, dst in pairs}
        with tqdm(total=len(futures), file=stderr, unit="file", disable=None) as bar:
            for fut in as_completed(futures):
                try:
                    fut.result()
                except NormalkitError as exc:
                    failures.append((futures[fut], str(exc)))
                except OSError as exc:
                    failures.append((futures[fut], f"{type(exc).__name__}: {exc}"))
                bar.update(1)
    if failures:
        print(f"{len(failures)} of {len(pairs)} file(s) failed:", file=stderr)
        for src, why in failures:
            print(f"  {src}: {why}", file=stderr)
    return len(failures)
