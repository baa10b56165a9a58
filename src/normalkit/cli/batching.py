"""The CLI side of batches: the options every batch command shares, folder batches (``generate 'dir/*.png'
-o out/``) and ``normalkit batch JOBS`` (a manifest), all through :mod:`normalkit.batch`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import IO

from ..batch.options import BatchOptions
from ..options import Options, add_arguments


def add_batch_options(p: argparse.ArgumentParser) -> None:
    add_arguments(p.add_argument_group("batches (several inputs, or -o a folder)"), BatchOptions)


def _executor(options: BatchOptions):
    """Made only when there is work: a resume with nothing left starts no cluster."""
    from ..batch import connect

    return lambda: connect(scheduler=options.scheduler, workers=options.workers)


def run_folder(args, paths: list[Path], *, command: str, options: Options, name: str, suffix: str,
               err: IO[str]) -> int:
    """Every input into the folder ``args.output``: one job each (the operation, its options as JSON, the
    paths), on the executor the options ask for. The folder is made when the first job starts."""
    from ..batch import Job, Ledger, run_jobs
    from ..batch.driver import default_ledger
    from ..batch.plan import plan_outputs

    batch = BatchOptions.from_namespace(args)
    pairs = plan_outputs(paths, Path(args.output), name=name, suffix=suffix)
    jobs = [Job.make(i + 1, command, {"input": str(src)}, str(dst), options) for i, (src, dst) in enumerate(pairs)]
    ledger = Ledger(batch.ledger or default_ledger(jobs))
    return run_jobs(jobs, executor=_executor(batch), ledger=ledger, resume=batch.resume, force=args.force,
                    retries=batch.retries, stderr=err, rows=False)


def cmd_batch(args, out: IO[str], err: IO[str]) -> int:
    from ..batch import Ledger, read_manifest, run_jobs
    from ..batch.driver import default_ledger

    batch = BatchOptions.from_namespace(args)
    jobs = read_manifest(args.jobs)  # every row checked: a bad one refuses the whole batch, naming it
    ledger = Ledger(batch.ledger or default_ledger(jobs, args.jobs))
    return run_jobs(jobs, executor=_executor(batch), ledger=ledger, resume=batch.resume, force=args.force,
                    retries=batch.retries, stderr=err, manifest=args.jobs)


def _manifest_help() -> str:
    from ..ops import OPERATIONS

    ops = [op for op in OPERATIONS.values() if op.batch]
    commands = "; ".join(f"{op.name} ({', '.join(op.inputs)})" for op in ops)
    return f"""A manifest is CSV (first line: the column names) or JSON Lines (one object a line). Each row is
one job: the column `command` and its input columns: {commands} (bake's `high` takes paths separated by ;,
`cage`, `normal_map` and `albedo` may be left empty), `output`, and any option of that command by its name
(`strength`, `kernel`, `min_z` or `min-z`, `size`, ...; switches take true/false). Empty cells mean the
default. Every row is checked before anything runs.

example (jobs.csv):
  command,input,high,low,output,strength,size
  generate,tex/rock.png,,,out/rock_n.png,12,
  bake,,hi/a.glb;hi/b.glb,lo/ab.glb,out/ab_n.png,,2048

  normalkit batch jobs.csv --workers 2
  normalkit batch jobs.csv --scheduler tcp://10.0.0.5:8786 --resume
"""


def add_parsers(sub) -> None:
    b = sub.add_parser("batch", help="run a manifest of jobs (CSV or JSON Lines), locally or on a Dask cluster",
                       description="Run the jobs of a manifest.", epilog=_manifest_help())
    b.add_argument("jobs", metavar="JOBS", help=".csv or .jsonl manifest")
    b.add_argument("--force", action="store_true", help="replace existing outputs")
    add_batch_options(b)
    b.set_defaults(func=cmd_batch)
