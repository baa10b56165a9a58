"""What the studio's routes share: the session and the server's own state (the newest preview of each view, the
requests running), reached by routes as a FastAPI dependency, and the request body reader with its cap."""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from importlib import resources
from typing import TYPE_CHECKING, Annotated, Any

from fastapi import Depends, Request

from ..errors import NormalkitError
from .session import Session

MAX_UPLOAD_BYTES = 256 << 20


class Studio:
    """One server's state: its session, and which preview of each page view is the newest."""

    def __init__(self, session: Session):
        self.session = session
        self.static = resources.files("normalkit.web").joinpath("static")
        self._latest: dict[str, int] = {}
        self._seq_lock = threading.Lock()
        self._busy = 0
        self._busy_lock = threading.Lock()

    def superseded(self, view: str | None, seq: int | None) -> bool:
        """A preview request older than one already seen for the same view: drop it, nothing queues."""
        if not view or seq is None:
            return False
        with self._seq_lock:  # keyed by the page's own view id: another page (or a reload) has its own sequence
            if seq < self._latest.get(view, -1):
                return True
            if len(self._latest) > 1000:
                self._latest.clear()
            self._latest[view] = seq
        return False

    @contextlib.contextmanager
    def cores_shared(self) -> Iterator[None]:
        """Concurrent requests share the cores: each one's kernels get cores / (requests running) threads, so
        eight clients do not start eight teams of threads that spin against each other."""
        import numba

        with self._busy_lock:
            self._busy += 1
            share = max(1, (os.cpu_count() or 1) // self._busy)
        numba.set_num_threads(min(share, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
        try:
            yield
        finally:
            with self._busy_lock:
                self._busy -= 1


def studio(request: Request) -> Studio:
    return request.app.state.studio


if TYPE_CHECKING:
    StudioDep = Any
else:  # the dependency every route takes
    StudioDep = Annotated[Studio, Depends(studio)]


async def read_body(request: Request) -> bytes:
    """The request's body, streamed, at most MAX_UPLOAD_BYTES."""
    length = request.headers.get("content-length")
    if length is not None and (not length.isdigit() or int(length) > MAX_UPLOAD_BYTES):
        raise NormalkitError(f"upload: at most {MAX_UPLOAD_BYTES >> 20} MB")
    chunks, total = [], 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > MAX_UPLOAD_BYTES:
            raise NormalkitError(f"upload: at most {MAX_UPLOAD_BYTES >> 20} MB")
        chunks.append(chunk)
    if not total:
        raise NormalkitError("upload: the request has no file in its body")
    return b"".join(chunks)
