"""Outputs, checked before any work: the suffix, the folder, an existing file."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from ..errors import NormalkitError


def check_output(path: str | os.PathLike, *, suffixes: Iterable[str], overwrite: bool,
                 option: str = "output") -> Path:
    """Refuse an output that cannot be written, before the work: its suffix, its folder, an existing file.
    The message starts with ``option`` (the CLI says ``-o``, ``--report``)."""
    from ..io._atomic import check_writable

    p = Path(path)
    allowed = tuple(suffixes)
    if p.suffix.lower() not in allowed:
        raise NormalkitError(f"{option} {p}: cannot write suffix {p.suffix or '(none)'!r}; expected one of "
                             f"{', '.join(allowed)}", option=option, file=str(p))
    try:
        return check_writable(p, overwrite=overwrite)
    except NormalkitError as exc:
        raise NormalkitError(str(exc), option=option, file=str(p)) from None


def about(name: str, exc: NormalkitError) -> NormalkitError:
    """``exc`` with its message naming ``name`` (a file or an option), unless it already does."""
    text = str(exc)
    if name in text:
        return exc
    return NormalkitError(f"{name}: {text}", option=exc.option, file=exc.file or name)


@contextlib.contextmanager
def naming(name: str) -> Iterator[None]:
    """Errors raised inside name ``name`` (a file or an option), unless they already do."""
    try:
        yield
    except NormalkitError as exc:
        wrapped = about(name, exc)
        if wrapped is exc:
            raise
        raise wrapped from None


def write_report(report: str | os.PathLike, summary: dict, beside: Path, *, overwrite: bool, indent: int = 1) -> Path:
    """The operation's JSON report, written atomically; if it cannot be, the file it reports on (``beside``) is
    removed too: the output and its report, or neither."""
    import json

    from ..io._atomic import atomic_path
    from ._result import finite

    try:
        with atomic_path(report, overwrite=overwrite) as tmp:
            tmp.write_text(json.dumps(finite(summary), indent=indent))
    except BaseException:
        beside.unlink(missing_ok=True)
        raise
    return Path(report)
