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
#: One request's work, estimated before it starts (multiply-adds: the kernels' and the blurs' taps per texel): at
#: most this much, about 10 s of a 2-core machine. The command line has no such cap: its time is its user's.
MAX_REQUEST_WORK = 4e10
#: Memory a map request holds at its peak, per texel (the height, the map, the PNG's rows and its bytes)
BYTES_PER_TEXEL = 16


def _memory_budget() -> int:
    """What the requests running at once may hold together: a quarter of the machine's memory, at most 8 GiB."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 8 << 30
    return int(min(8 << 30, total // 4))


MEMORY_BUDGET = _memory_budget()


class Refused(Exception):
    """A request the studio will not run now (413: never at this size; 503: not while others run), said in one
    line that names what to change."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


def map_cost(shape: tuple[int, ...], options: Any, max_size: int | None = None,
             surface: str = "normal") -> tuple[float, int]:
    """(multiply-adds, bytes) of one map of an image of this shape: the texels computed (a reduced preview
    computes every k-th, its blur scaled by 1/k, as :func:`normalkit.web.session.normals` does) times the taps
    of the derivative kernel and of each Gaussian (scipy's, truncated at 4 sigma, two passes), and of the
    ``surface`` map beside it (ao: radius x directions samples)."""
    import math

    from ..generate.normals import _weights, band_sigma

    h, w = int(shape[0]), int(shape[1])
    step = math.ceil(max(h, w) / max_size) if max_size and max(h, w) > max_size else 1
    texels = math.ceil(h / step) * math.ceil(w / step)

    def gaussian(sigma: float) -> int:
        return 2 * (2 * int(4 * sigma + 0.5) + 1) if sigma > 0 else 0

    taps = 32 + gaussian(min(options.blur, max(h, w)) / step)  # a wider blur is the operation's to refuse
    weights = _weights(options.weights)
    taps += sum(gaussian(band_sigma(i)) + 25 for i, wgt in enumerate(weights) if wgt and len(weights) > 1)
    if surface == "ao":  # a bilinear sample (about 12 operations) per step and direction
        taps += 12 * options.ao_radius * options.ao_directions
    elif surface in ("height", "curvature"):
        taps += 40
    elif surface == "roughness":  # three Gaussians of the normals' components
        taps += 40 + 3 * gaussian(options.roughness_radius)
    extra = 0 if surface == "normal" else 24  # the float64 relief the surface maps are made from
    if options.seamless:  # the height and its three shifted copies, in float64
        extra += 40
    return float(texels) * taps, texels * (BYTES_PER_TEXEL + 8 * (len(weights) > 1) + extra)


class Studio:
    """One server's state: its session, and which preview of each page view is the newest."""

    def __init__(self, session: Session):
        self.session = session
        self.static = resources.files("normalkit.web").joinpath("static")
        self._latest: dict[str, int] = {}
        self._seq_lock = threading.Lock()
        self._busy = 0
        self._busy_lock = threading.Lock()
        self._held = 0  # bytes the running requests hold (their estimates)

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
        from .._native import set_threads  # for this thread's kernel calls

        with self._busy_lock:
            self._busy += 1
            share = max(1, (os.cpu_count() or 1) // self._busy)
        set_threads(share)
        try:
            yield
        finally:
            with self._busy_lock:
                self._busy -= 1


    @contextlib.contextmanager
    def bounded(self, work: float, memory: int, *, what: str) -> Iterator[None]:
        """Run a request whose cost was estimated, or refuse it before any work: too costly for one request
        (413) or, with the others running, for the memory budget (503)."""
        if work > MAX_REQUEST_WORK:
            raise Refused(413, f"{what}: too much work for one request (a smaller blur or fewer bands, a reduced "
                               f"preview, or the command line)")
        if memory > MEMORY_BUDGET:
            raise Refused(413, f"{what}: needs {memory / 2**30:.1f} GiB, over the studio's "
                               f"{MEMORY_BUDGET / 2**30:.1f} GiB (a reduced preview, or the command line)")
        with self._busy_lock:
            if self._held + memory > MEMORY_BUDGET:
                raise Refused(503, f"{what}: busy with other requests' memory; try again when they are done")
            self._held += memory
        try:
            yield
        finally:
            with self._busy_lock:
                self._held -= memory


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
