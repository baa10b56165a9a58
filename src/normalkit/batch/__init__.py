"""Batches: one mechanism for every command that maps inputs to outputs, run on processes of this machine or
on a Dask cluster, resumable through a ledger, surviving failed jobs and dead workers.

``jobs`` holds a job (an operation's name, its options as JSON, its paths by role) and runs it by calling the
operation (so outputs are the bytes a typed command writes), ``manifest`` reads and checks CSV / JSON Lines
manifests, ``storage`` stages URLs, ``ledger`` records finished jobs, ``executors`` runs groups of them locally or
on Dask, ``driver`` ties it together.
docs/scaling.md says how to use it on a laptop and on a cluster.
"""

from .driver import group_jobs, run_jobs
from .executors import DaskExecutor, LocalExecutor, connect
from .jobs import Job, Result, run_group, run_job
from .ledger import Ledger
from .manifest import read_manifest

__all__ = ["DaskExecutor", "Job", "Ledger", "LocalExecutor", "Result", "connect", "group_jobs", "read_manifest",
           "run_group", "run_job", "run_jobs"]
