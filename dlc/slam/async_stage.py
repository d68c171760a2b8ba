"""A stage's work on a background thread: hand items over, process them in order, join.

:class:`AsyncStage` owns the worker thread. What it hands across is a copy (``copy=``), so
the worker may change its item (e.g. replace a keyframe's local map by the denoised one)
while the per-scan path keeps its own object untouched. A worker error is re-raised on the
calling thread at the next :meth:`submit` or at :meth:`close`. :meth:`cancel` stops a run that
ended early: the item at hand finishes, the rest is dropped, the thread is joined (a process
must not exit with the worker inside native code: that aborts it).
"""

from __future__ import annotations

import queue
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass
class Handover(Generic[T]):
    """One item as the worker receives it.

    Attributes:
        item: the copy handed across.
        queued_at: ``time.perf_counter()`` when it was submitted.
        waiting: how many hand-overs were still queued behind it when the worker took it
            (0 when run inline).
    """

    item: T
    queued_at: float
    waiting: int = 0


class AsyncStage(Generic[T]):
    """Runs ``work(handover)`` for every submitted item, in submission order.

    Args:
        work: the processing function (runs on the worker thread when ``asynchronous``).
        copy: makes the copy that is handed across.
        asynchronous: process on a background thread; else inline in :meth:`submit`.
        name: the thread's name.
    """

    def __init__(self, work: Callable[[Handover[T]], None], copy: Callable[[T], T],
                 asynchronous: bool = True, name: str = "dlc-stage"):  # fmt: skip
        self.work = work
        self.copy = copy
        self.name = name
        self.asynchronous = bool(asynchronous)
        self._queue: queue.Queue[Handover[T] | None] = queue.Queue()
        self._error: BaseException | None = None
        self._cancelled = False
        self._thread: threading.Thread | None = None
        if self.asynchronous:
            self._thread = threading.Thread(target=self._run, name=name, daemon=True)
            self._thread.start()

    def submit(self, item: T) -> None:
        """Hand a copy of ``item`` over (raises an earlier worker error first)."""
        self.raise_error()
        handover = Handover(self.copy(item), time.perf_counter())
        if self._thread is not None:
            self._queue.put(handover)
        else:
            self.work(handover)

    def close(self) -> None:
        """Process what is queued, stop the thread, re-raise a worker error."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        self.raise_error()

    def cancel(self) -> None:
        """Drop what is queued, let the item at hand finish, join the thread; a worker error
        is dropped too (the run already stops for another reason)."""
        self._cancelled = True
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        self._error = None

    def raise_error(self) -> None:
        """Re-raise (once) an error the worker met, as ``RuntimeError`` from it."""
        if self._error is not None:
            err, self._error = self._error, None
            raise RuntimeError(f"{self.name} worker failed: {err}") from err

    def _run(self) -> None:
        while True:
            handover = self._queue.get()
            if handover is None:
                return
            if self._error is not None or self._cancelled:
                continue  # drain after a failure (the calling thread re-raises it) or cancel
            handover.waiting = self._queue.qsize()
            try:
                self.work(handover)
            except BaseException as err:  # noqa: BLE001 - handed to the calling thread
                err.add_note(traceback.format_exc())
                self._error = err
