"""Where jobs run: processes on this machine, or a Dask cluster (an existing one, or a LocalCluster of N
processes). Both take groups of jobs and yield each group's results as it finishes."""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, wait

from ..errors import NormalkitError
from .jobs import Job, Result, run_group


def _crashed(group: Sequence[Job], exc: BaseException) -> list[Result]:
    why = f"{type(exc).__name__}: {exc}".strip()
    return [Result(j.key, j.row, j.output, "crashed", why[:300]) for j in group]


def _worker_init() -> None:
    """A worker ends its job when the driver says so: SIGTERM (and SIGHUP) stop it with its temporary files
    removed; Ctrl-C at the terminal, which reaches every process of the group, is the driver's to handle (it lets
    the running jobs finish, and stops them only at a second one)."""
    import signal

    from .._signals import install_signal_handlers

    install_signal_handlers()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalExecutor:
    """Worker processes on this machine (spawned: forking a process whose threads run is not safe). Only as many
    groups as there are workers are handed to the pool at a time, so that after an interrupt nothing queued starts."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self.name = f"{self.workers} local process(es)"
        self.dashboard = None
        self._pool: ProcessPoolExecutor | None = None
        self._running: dict = {}  # future -> (group, tries): handed to the pool
        self._queued: list = []  # (group, tries) not handed out yet

    def _submit(self, threads: int) -> None:
        assert self._pool is not None
        while self._queued and len(self._running) < self.workers:
            group, tries = self._queued.pop(0)
            self._running[self._pool.submit(run_group, group, threads)] = (group, tries)

    def results(self, groups: Sequence[list[Job]], *, retries: int = 0) -> Iterator[list[Result]]:
        threads = max(1, (os.cpu_count() or 1) // self.workers)  # a worker's share of the cores for its kernels
        if self._pool is None and groups:
            self._pool = ProcessPoolExecutor(max_workers=min(self.workers, len(groups)),
                                             mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init)
        self._queued = [(g, 0) for g in groups]
        self._submit(threads)
        while self._running:
            done, _ = wait(list(self._running), return_when="FIRST_COMPLETED")
            for fut in done:
                group, tries = self._running.pop(fut)
                exc = fut.exception()
                if exc is None:
                    yield fut.result()
                elif tries < retries and not isinstance(exc, KeyboardInterrupt):
                    self._queued.insert(0, (group, tries + 1))
                else:
                    yield _crashed(group, exc)
            self._submit(threads)

    def running(self) -> int:
        """Jobs handed to a worker and not finished (what an interrupt waits for)."""
        return sum(len(g) for f, (g, _) in self._running.items() if not f.done())

    def drain(self) -> Iterator[list[Result]]:
        """After an interrupt: drop the queued groups, let the running ones finish, and yield their results
        (so that the ledger lists every output that exists)."""
        self._queued = []
        running = list(self._running)
        self._running = {}
        for fut in wait(running).done:
            if fut.exception() is None:
                yield fut.result()

    def close(self, *, cancel: bool = False, kill: bool = False) -> None:
        if self._pool is None:
            return
        if kill:  # a second interrupt: SIGTERM stops each job where it is, its temporary files removed
            for proc in list(getattr(self._pool, "_processes", {}).values()):
                with contextlib.suppress(OSError):
                    proc.terminate()
        self._pool.shutdown(wait=True, cancel_futures=cancel)
        self._pool = None


class DaskExecutor:
    """A Dask cluster: ``client.map(..., pure=False, retries=n)`` and ``as_completed``. A worker that dies is
    survived: the scheduler gives its tasks to another worker."""

    def __init__(self, client, *, cluster=None, owns_client: bool = False):
        self.client, self.cluster, self.owns_client = client, cluster, owns_client or cluster is not None
        n = len(client.scheduler_info(n_workers=-1).get("workers", {}))
        self.workers = n
        self.name = f"Dask cluster at {client.scheduler.address} ({n} worker(s))"
        self.dashboard = client.dashboard_link if "dashboard" in client.scheduler_info().get("services", {}) \
            else None
        self._futures: list = []

    def results(self, groups: Sequence[list[Job]], *, retries: int = 0) -> Iterator[list[Result]]:
        from distributed import as_completed

        self._futures = self.client.map(run_group, list(groups), pure=False, retries=retries)
        index = {f.key: g for f, g in zip(self._futures, groups, strict=True)}
        for fut in as_completed(self._futures):
            if fut.status == "finished":
                yield fut.result()
            else:
                yield _crashed(index[fut.key], fut.exception() or RuntimeError(fut.status))

    def running(self) -> int:
        return sum(not f.done() for f in self._futures)

    def drain(self) -> Iterator[list[Result]]:
        """After an interrupt: cancel what has not finished (a running task may still finish on its worker)."""
        if self._futures:
            self.client.cancel(self._futures)
        return iter(())

    def close(self, *, cancel: bool = False, kill: bool = False) -> None:
        if cancel and self._futures:
            self.client.cancel(self._futures)
        self._futures = []
        if self.owns_client:  # a client (and perhaps a LocalCluster) this batch made; a caller's stays open
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


#: the whole connection to a scheduler, handshake included, in seconds (Dask's own timeout covers the TCP connect)
CONNECT_SECONDS = 15.0


def _client(Client, address: str):  # noqa: N803 - the class
    """A Client of the scheduler at ``address``, or one line saying there is none: the connection runs on a thread
    with a deadline (a port that accepts and never answers would hold Dask's handshake for minutes), and what a
    server that is not a scheduler makes Dask raise (an HTTP server's reply read as a frame of exabytes) is
    reported as that."""
    import threading

    box: dict = {}

    def run() -> None:
        try:
            box["client"] = Client(address, timeout="10s")
        except BaseException as exc:  # noqa: BLE001 - reported below, on the caller's thread
            box["error"] = exc

    t = threading.Thread(target=run, name="normalkit-dask-connect", daemon=True)
    t.start()
    t.join(CONNECT_SECONDS)
    if t.is_alive():
        raise NormalkitError(f"no Dask scheduler at {address} (no answer in {CONNECT_SECONDS:g} s)",
                             option="scheduler")
    exc = box.get("error")
    if exc is None:
        return box["client"]
    if isinstance(exc, MemoryError):
        why = "the server there does not speak Dask's protocol"
    elif isinstance(exc, (OSError, TimeoutError, ValueError)):
        why = str(exc).splitlines()[0][:200] or type(exc).__name__
    else:
        why = f"{type(exc).__name__}: {str(exc)[:200]}"
    raise NormalkitError(f"no Dask scheduler at {address} ({why})", option="scheduler")


def connect(*, scheduler: str | None = None, workers: int | None = None):
    """The executor the options ask for: ``scheduler`` (or $DASK_SCHEDULER_ADDRESS) an existing cluster,
    ``workers`` a LocalCluster of that many processes, neither processes on this machine as before."""

    from .options import scheduler_address

    address = scheduler
    if address is None and "DASK_SCHEDULER_ADDRESS" in os.environ:
        address = scheduler_address(os.environ["DASK_SCHEDULER_ADDRESS"], what="DASK_SCHEDULER_ADDRESS")
    if address is None and workers is None:
        return LocalExecutor()
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise NormalkitError("--scheduler/--workers need Dask: pip install 'normalkit[cluster]'") from None
    if address is not None:
        return DaskExecutor(_client(Client, scheduler_address(address)), owns_client=True)
    assert workers is not None
    # the dashboard (when bokeh is installed) and the scheduler's HTTP endpoints on a free port, never 8787's
    # Dask's own log lines (nanny restarts, "unmanaged memory" and port warnings) stay out of the terminal:
    # what the batch has to say it says itself (NORMALKIT_DEBUG lets them through)
    quiet = logging.DEBUG if os.environ.get("NORMALKIT_DEBUG") else logging.CRITICAL
    cluster = LocalCluster(n_workers=workers, threads_per_worker=max(1, (os.cpu_count() or 1) // workers),
                           processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=quiet)
    return DaskExecutor(Client(cluster), cluster=cluster)
