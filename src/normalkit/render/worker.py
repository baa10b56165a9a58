"""A render worker: one thread owns the GL context; other threads submit jobs and wait on futures.

A moderngl context belongs to the thread that made it, so a server (or a GUI callback) must not
call the renderer from whichever thread it happens to be on::

    with RenderWorker() as worker:
        result = worker.render(scene, settings).result()
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any


class RenderWorker:
    def __init__(self) -> None:
        self._jobs: queue.Queue = queue.Queue()
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="normalkit-render", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise self._error

    def _run(self) -> None:
        from .renderer import Renderer

        try:
            renderer = Renderer()
        except BaseException as exc:  # reported to the constructor's thread
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        while True:
            job = self._jobs.get()
            if job is None:
                break
            fn, fut = job
            if fut.set_running_or_notify_cancel():
                try:
                    fut.set_result(fn(renderer))
                except BaseException as exc:
                    fut.set_exception(exc)
        renderer.release()

    def submit(self, fn: Callable[[Any], Any]) -> Future:
        """Run ``fn(renderer)`` on the render thread."""
        fut: Future = Future()
        self._jobs.put((fn, fut))
        return fut

    def render(self, scene, settings=None) -> Future:
        return self.submit(lambda r: r.render(scene, settings))

    def close(self) -> None:
        if self._thread.is_alive():
            self._jobs.put(None)
            self._thread.join()

    def __enter__(self) -> RenderWorker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
