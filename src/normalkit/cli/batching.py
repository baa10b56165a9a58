"""The CLI side of batches: the options every batch command shares, folder batches (``generate 'dir/*.png'
-o out/``) and ``normalkit batch JOBS`` (a manifest), all through :mod:`normalkit.batch`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import IO

from ._common import whole

BATCH_OPTIONS = ("scheduler", "workers", "ledger", "resume", "retries")


def add_batch_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("batches (several inputs, or -o a folder)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on this Dask scheduler, e.g. tcp://HOST:8786 (also $DASK_SCHEDULER_ADDRESS)")
    g.add_argument("--workers", type=whole(lo=1, hi=1024), metavar="N",
                   help="run on a Dask LocalCluster of N processes on this machine")
    g.add_argument("--ledger", metavar="PATH", help="where finished jobs are recorded (default: "
                   ".normalkit-ledger.jsonl in the output folder)")
    g.add_argument("--resume", action="store_true", help="skip jobs the ledger lists as done with unchanged inputs")
    g.add_argument("--retries", type=whole(lo=0, hi=100), default=0, metavar="N",
                   help="run a job again up to N times after a worker fault")


def job_argv(args: argparse.Namespace, command: str) -> list[str]:
    """The options of ``args`` that differ from the command's defaults, as command-line words."""
    from . import command_parser

    sub = command_parser(command)
    skip = {"output", "force", "ext", "help", "json", *BATCH_OPTIONS}
    argv: list[str] = []
    for action in sub._actions:
        opts = [o for o in action.option_strings if o.startswith("--")]
        if not opts or action.dest in skip:
            continue
        value = getattr(args, action.dest, None)
        if value == action.default:
            continue
        argv += [opts[0]] if action.nargs == 0 else [opts[0], str(value)]
    return argv


def _executor(args):
    from ..batch import connect

    return connect(scheduler=args.scheduler, workers=args.workers)


def run_folder(args, paths: list[Path], *, command: str, name: str, suffix: str, err: IO[str]) -> int:
    """Every input into the folder ``args.output``: one job each, on the executor the options ask for."""
    from ..batch import Job, Ledger, run_jobs
    from ..batch.driver import default_ledger
    from ..batch.plan import plan_outputs

    folder = Path(args.output)
    pairs = plan_outputs(paths, folder, name=name, suffix=suffix)
    argv = tuple(job_argv(args, command))
    jobs = [Job(i + 1, command, (str(src),), str(dst), argv, (str(src),)) for i, (src, dst) in enumerate(pairs)]
    ledger = Ledger(args.ledger or default_ledger(jobs))
    folder.mkdir(parents=True, exist_ok=True)
    return run_jobs(jobs, executor=_executor(args), ledger=ledger, resume=args.resume, force=args.force,
                    retries=args.retries, stderr=err, rows=False)


def cmd_batch(args, out: IO[str], err: IO[str]) -> int:
    from ..batch import Ledger, read_manifest, run_jobs
    from ..batch.driver import default_ledger

    jobs = read_manifest(args.jobs)  # every row checked: a bad one refuses the whole batch, naming it
    ledger = Ledger(args.ledger or default_ledger(jobs, args.jobs))
    return run_jobs(jobs, executor=_executor(args), ledger=ledger, resume=args.resume, force=args.force,
                    retries=args.retries, stderr=err)


MANIFEST_HELP = """A manifest is CSV (first line: the column names) or JSON Lines (one object a line). Each row is
one job: the column `command` (generate, convert, check, tangents, bake), its inputs (`input`; for bake `high`
(paths separated by ;), `low` and optionally `cage`), `output`, and any option of that command by its name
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
                       description="Run the jobs of a manifest.", epilog=MANIFEST_HELP)
    b.add_argument("jobs", metavar="JOBS", help=".csv or .jsonl manifest")
    b.add_argument("--force", action="store_true", help="replace existing outputs")
    add_batch_options(b)
    b.set_defaults(func=cmd_batch)
