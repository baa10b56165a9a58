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


class Ledger:
    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.records: dict[str, dict] = {}
        if self.path.exists():
            for line in self.path.read_text(encoding="utf-8", errors="replace").splitlines():
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:  # a line torn by a stop in the middle of writing it
                    continue
                if isinstance(rec, dict) and "key" in rec:
                    self.records[rec["key"]] = rec
        self._fh: IO[str] | None = None
        self._synced = 0.0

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
        if self._fh is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open for the batch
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
