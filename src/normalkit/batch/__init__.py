"""Batches: one mechanism for every command that maps inputs to outputs, run on processes of this machine or
on a Dask cluster, resumable through a ledger, surviving failed jobs and dead workers.

``jobs`` holds a job (an operation's name, its options as JSON, its paths by role) and runs it by calling the
operation (so outputs are the bytes a typed command writes), ``manifest`` reads and checks CSV / JSON Lines
manifests, ``storage`` stages URLs, ``ledger`` records finished jobs, ``executors`` runs groups of them locally or
on Dask, ``driver`` ties it together.
docs/scaling.md says how to use it on a laptop and on a cluster.
"""

from __future__ import annotations

from .._lazy import lazy

#: names by the module that holds them, imported when first used (the command line's parser reads
#: normalkit.batch.options at start-up, and that should not load the driver, Dask's client or the ledger)
_LAZY = {"group_jobs": "driver", "run_jobs": "driver", "DaskExecutor": "executors", "LocalExecutor": "executors",
         "connect": "executors", "Job": "jobs", "Result": "jobs", "run_group": "jobs", "run_job": "jobs",
         "Ledger": "ledger", "read_manifest": "manifest"}

__all__ = ["DaskExecutor", "Job", "Ledger", "LocalExecutor", "Result", "connect", "group_jobs", "read_manifest",
           "run_group", "run_job", "run_jobs"]


__getattr__, __dir__ = lazy(__name__, _LAZY, __all__)
