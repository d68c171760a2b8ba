"""SIGINT and SIGTERM during a run: one exception on the main thread, raised once.

Inside :func:`stop_on_signals` the first SIGINT (Ctrl-C) or SIGTERM raises
:class:`RunInterrupted`, a ``KeyboardInterrupt``, on the main thread: the run loop stops, every
stage is closed (the keyframe worker joined) and the run's status becomes ``interrupted``.
Signals after the first are ignored until the block ends, so a second Ctrl-C cannot cut the
cleanup short. A signal the process was started to ignore (``nohup``, a background job) stays
ignored. ``exit_code`` follows the shell convention 128 + signal number: 130 for SIGINT,
143 for SIGTERM.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by a signal: ``signal_name`` (``SIGINT``, ``SIGTERM``), ``exit_code``,
    and ``frames_done`` (poses written; set once the run has recorded its status)."""

    def __init__(self, signum: int):
        self.signal_name = signal.Signals(signum).name
        self.exit_code = 128 + int(signum)
        self.frames_done: int | None = None
        super().__init__(self.signal_name)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """SIGINT / SIGTERM raise :class:`RunInterrupted` (once) inside the block; the earlier
    handlers come back after it. Off the main thread (where Python cannot take signals)
    nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    fired: list[int] = []

    def handler(signum: int, _frame) -> None:
        if not fired:
            fired.append(signum)
            raise RunInterrupted(signum)

    previous = {
        s: signal.signal(s, handler) for s in SIGNALS if signal.getsignal(s) != signal.SIG_IGN
    }
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old if old is not None else signal.SIG_DFL)
