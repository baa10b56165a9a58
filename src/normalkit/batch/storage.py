"""Where a job's files are: local paths, ``file://`` or URLs of any fsspec filesystem (s3://, gs://, ...), hashed
for the ledger and staged to local paths for the operation."""

from __future__ import annotations

import contextlib
import hashlib
import os
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .jobs import Job


def sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with _open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def is_url(path: str) -> bool:
    return "://" in path and not path.startswith("file://")


def local(path: str) -> str:
    return path[len("file://"):] if path.startswith("file://") else path


def _open(path: str, mode: str):
    if is_url(path):
        import fsspec

        return fsspec.open(path, mode).open()
    return open(local(path), mode)


@contextlib.contextmanager
def staged(job: Job) -> Any:
    """Local paths for the job's inputs (by role) and output: URLs (s3://, gs://, ... through fsspec) are copied
    in and the output copied out under a temporary name, then moved into place."""
    import tempfile

    def mapped(value: Any, where: dict[str, str]) -> Any:
        return [where.get(p, p) for p in value] if isinstance(value, tuple) else where.get(value, value)

    if not any(is_url(p) for p in (*job.files, job.output)):
        plain = {f: local(f) for f in job.files}
        yield {r: mapped(p, plain) for r, p in job.inputs}, local(job.output)
        return
    import fsspec

    with tempfile.TemporaryDirectory(prefix="normalkit-job-") as tmp:
        where = {}
        for i, src in enumerate(job.files):
            dst = os.path.join(tmp, f"in{i}_{os.path.basename(src)}")
            if is_url(src):
                fsspec.open(src).fs.get(src, dst)
            else:
                dst = local(src)
            where[src] = dst
        out = os.path.join(tmp, "out_" + os.path.basename(job.output)) if is_url(job.output) else local(job.output)
        yield {r: mapped(p, where) for r, p in job.inputs}, out
        if is_url(job.output):
            fs = fsspec.open(job.output).fs
            partial = job.output + ".partial"
            fs.put(out, partial)
            fs.mv(partial, job.output)


