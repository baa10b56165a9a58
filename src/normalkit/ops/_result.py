"""What an operation returns: the files it wrote, a report, and what it has to say, as data."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class Result:
    """The outcome of one operation.

    ``outputs`` are the files written (complete: each was renamed into place); ``report`` is JSON-safe;
    ``notes`` and ``warnings`` are sentences a front end shows (the CLI as ``note: ...`` / ``warning: ...`` on
    standard error); ``summary`` is the one line that says what was written; ``data`` holds arrays where the
    operation made some that a caller may want (a check's report object, a rendered frame)."""

    outputs: list[Path] = field(default_factory=list)
    report: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    summary: str = ""
    data: Any = None
    #: set when the operation ran but its result counts as a failure (``check --strict`` of an invalid map):
    #: the sentence that says why; the CLI exits 1 and a batch records the job as failed
    failed: str = ""


def finite(obj: Any) -> Any:
    """``obj`` with NaN and infinities (not JSON) as None, through dicts, lists and tuples."""
    import math

    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj
