"""The ledger: one JSON Lines file that records every finished job (done or failed) as it finishes.

Only the batch's driver writes it, one complete line per job, flushed at once (and synced to disk at most a
second later: a million fsyncs would cost more than the jobs), so that a stop at any moment (Ctrl-C, a killed
driver) leaves every line whole but perhaps the last, which reading ignores. A record holds
the job's key (command, options, output), the SHA-256 of each input and of the output, and the input files'
size and modification time, which let ``--resume`` skip unchanged inputs without hashing them again.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import IO

from .jobs import Job, Result
from .storage import is_url, local, sha256_file

SYNC_SECONDS = 1.0


def fingerprint(path: str) -> list:
    """(size, mtime in ns) of a local file, or what fsspec says of a URL; [] when it is missing."""
    try:
        if is_url(path):
            import fsspec

            f = fsspec.open(path)
            info = f.fs.info(f.path)
            return [info.get("size"), str(info.get("mtime") or info.get("LastModified") or info.get("ETag"))]
        st = os.stat(local(path))
        return [st.st_size, st.st_mtime_ns]
    except (OSError, ImportError, ValueError):
        return []


def valid_record(rec: object) -> bool:
    """A ledger line as :meth:`Ledger.record` writes it: the fields resuming reads, of the types it reads."""
    if not isinstance(rec, dict) or not isinstance(rec.get("key"), str) or not isinstance(rec.get("status"), str):
        return False
    inputs = rec.get("inputs", {})
    if not isinstance(inputs, dict):
        return False
    return all(isinstance(k, str) and isinstance(v, dict) and isinstance(v.get("sha256", ""), str)
               and isinstance(v.get("fingerprint", []), list) for k, v in inputs.items())


class Ledger:
    """The records of a ledger file; lines that are not records (a torn last line, another program's text) are
    skipped and counted in ``skipped``."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.records: dict[str, dict] = {}
        self.skipped = 0
        if self.path.is_dir():
            from ..errors import NormalkitError

            raise NormalkitError(f"--ledger {self.path}: is a folder; name a file", option="ledger")
        if self.path.exists():
            with open(self.path, encoding="utf-8", errors="replace") as fh:
                for line in fh:
                    if not line.strip():
                        continue
                    try:
                        rec = json.loads(line)
                    except (json.JSONDecodeError, RecursionError):  # a line torn by a stop while it was written
                        rec = None
                    if valid_record(rec):
                        self.records[rec["key"]] = rec
                    else:
                        self.skipped += 1
        self._fh: IO[str] | None = None
        self._synced = 0.0

    def open(self) -> None:
        """Open for appending now, before any work: a ledger that cannot be written refuses the batch."""
        from ..errors import NormalkitError

        if self._fh is not None:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            torn = False
            if self.path.exists() and self.path.stat().st_size:  # a crash while appending left half a line:
                with open(self.path, "rb") as fh:  # end it, so the next record starts a line of its own
                    fh.seek(-1, os.SEEK_END)
                    torn = fh.read(1) != b"\n"
            self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open for the batch
            if torn:
                self._fh.write("\n")
        except OSError as exc:
            raise NormalkitError(f"--ledger {self.path}: cannot be written ({exc.strerror or exc})",
                                 option="ledger", file=str(self.path)) from None

    def is_done(self, job: Job) -> bool:
        """Finished before with the same command, options and output, and inputs of the same content."""
        rec = self.records.get(job.key)
        if rec is None or rec.get("status") != "done" or not _exists(job.output):
            return False
        for f in job.files:
            old = rec.get("inputs", {}).get(f, {})
            if old.get("fingerprint") == fingerprint(f):
                continue
            try:  # touched, perhaps changed: compare contents
                if sha256_file(f) != old.get("sha256"):
                    return False
            except OSError:
                return False
        return True

    def record(self, job: Job, result: Result) -> None:
        self.open()
        assert self._fh is not None
        rec = {"key": job.key, "row": job.row, "command": job.command, "options": job.option_values,
               "inputs": {f: {"sha256": result.input_sha256.get(f, ""), "fingerprint": fingerprint(f)}
                          for f in job.files},
               "output": job.output, "output_sha256": result.output_sha256, "status": result.status,
               "error": result.error, "seconds": result.seconds, "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}
        self._fh.write(json.dumps(rec) + "\n")
        self._fh.flush()  # whole lines reach the OS at once: a killed driver loses nothing
        now = time.monotonic()
        if now - self._synced >= SYNC_SECONDS:  # and the disk within a second: a power cut loses at most that
            os.fsync(self._fh.fileno())
            self._synced = now
        self.records[job.key] = rec

    def close(self) -> None:
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None


def _exists(path: str) -> bool:
    if is_url(path):
        try:
            import fsspec

            f = fsspec.open(path)
            return bool(f.fs.exists(f.path))
        except (ImportError, ValueError, OSError):
            return False
    return os.path.exists(local(path))
