"""The options every batch shares (folder batches and ``normalkit batch``), declared once."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import NormalkitError
from ..options import Options, option

SCHEMES = ("tcp", "tls")


def scheduler_address(text: str, *, what: str = "scheduler") -> str:
    """A Dask scheduler's address: tcp://HOST:PORT, tls://HOST:PORT or HOST:PORT (a port 1-65535; an IPv6 host
    in brackets); refused with one line naming ``what`` otherwise. Returns the address with its scheme."""
    from urllib.parse import urlsplit

    t = text.strip()
    shown = repr(t[:80])
    usage = f"{what} {shown}: expected tcp://HOST:PORT (or tls://, or HOST:PORT)"
    if not t or not t.isprintable():
        raise NormalkitError(usage, option=what)
    if "://" not in t:
        t = "tcp://" + t
    try:
        parts = urlsplit(t)
        port, host = parts.port, parts.hostname
    except ValueError:
        raise NormalkitError(usage, option=what) from None
    if parts.scheme not in SCHEMES:
        raise NormalkitError(f"{what} {shown}: the {parts.scheme!r} protocol is not supported; expected "
                             f"tcp://HOST:PORT or tls://HOST:PORT", option=what)
    if not host or port is None or not 1 <= port <= 65535 or parts.path not in ("", "/") or parts.query:
        raise NormalkitError(usage, option=what)
    return t


@dataclass(frozen=True)
class BatchOptions(Options):
    operation = "batch"
    scheduler: str | None = option(None, "run on this Dask scheduler, e.g. tcp://HOST:8786 (also "
                                   "$DASK_SCHEDULER_ADDRESS)", metavar="ADDRESS", validate=scheduler_address)
    workers: int | None = option(None, "run on a Dask LocalCluster of N processes on this machine", lo=1, hi=1024,
                                 metavar="N")
    ledger: str | None = option(None, "where finished jobs are recorded (default: .normalkit-ledger.jsonl in the "
                                "output folder)", metavar="PATH")
    resume: bool = option(False, "skip jobs the ledger lists as done with unchanged inputs")
    retries: int = option(0, "run a job again up to N times after a worker fault", lo=0, hi=100, metavar="N")
