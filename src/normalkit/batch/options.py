"""The options every batch shares (folder batches and ``normalkit batch``), declared once."""

from __future__ import annotations

from dataclasses import dataclass

from ..options import Options, option


@dataclass(frozen=True)
class BatchOptions(Options):
    operation = "batch"
    scheduler: str | None = option(None, "run on this Dask scheduler, e.g. tcp://HOST:8786 (also "
                                   "$DASK_SCHEDULER_ADDRESS)", metavar="ADDRESS")
    workers: int | None = option(None, "run on a Dask LocalCluster of N processes on this machine", lo=1, hi=1024,
                                 metavar="N")
    ledger: str | None = option(None, "where finished jobs are recorded (default: .normalkit-ledger.jsonl in the "
                                "output folder)", metavar="PATH")
    resume: bool = option(False, "skip jobs the ledger lists as done with unchanged inputs")
    retries: int = option(0, "run a job again up to N times after a worker fault", lo=0, hi=100, metavar="N")
