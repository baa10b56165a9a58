"""Batches: one mechanism for every command that maps inputs to outputs, run on processes of this machine or
on a Dask cluster, resumable through a ledger, surviving failed jobs and dead workers.

``jobs`` holds a job (an operation's name, its options as JSON, its paths by role) and runs it by calling the
operation (so outputs are the bytes a typed command writes), ``manifest`` reads and checks CSV / JSON Lines
manifests, ``storage`` stages URLs, ``ledger`` records finished jobs, ``executors`` runs groups of them locally or
on Dask, ``driver`` ties it together.
docs/scaling.md says how to use it on a laptop and on a cluster.
"""

from __future__ import annotations

import importlib
from typing import Any

#: names by the module that holds them, imported when first used (the command line's parser reads
#: normalkit.batch.options at start-up, and that should not load the driver, Dask's client or the ledger)
_LAZY = {"group_jobs": "driver", "run_jobs": "driver", "DaskExecutor": "executors", "LocalExecutor": "executors",
         "connect": "executors", "Job": "jobs", "Result": "jobs", "run_group": "jobs", "run_job": "jobs",
         "Ledger": "ledger", "read_manifest": "manifest"}

__all__ = ["DaskExecutor", "Job", "Ledger", "LocalExecutor", "Result", "connect", "group_jobs", "read_manifest",
           "run_group", "run_job", "run_jobs"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
