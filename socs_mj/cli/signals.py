"""SIGINT and SIGTERM: a command ends on either as on Ctrl-C, and a run stops between ticks.

A run killed by `kill` (SIGTERM) or `timeout` must leave what Ctrl-C leaves: a
complete log, its summary and its picture. While a run steps, the first signal only
asks it to stop, and the run stops after the tick it is in, so its log, summary and
picture end on the same state and `socs replay --verify` can re-simulate up to it.
A second signal stops at once. Outside a run, either signal raises KeyboardInterrupt.
"""

from __future__ import annotations

import contextlib
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Stop:
    """The signals a command has received; its exit code is 128 + the first one."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.deferred = False

    def __call__(self) -> bool:
        """Whether a signal asked the run to stop (the run's `stop` callback)."""
        return self.deferred and self.signum is not None

    @property
    def exit_code(self) -> int:
        return 128 + (self.signum or signal.SIGINT)

    def handle(self, signum: int, frame) -> None:
        """Note the signal; raise unless a run will stop at its next tick by itself."""
        del frame
        first = self.signum is None
        self.signum = self.signum or signum
        if not (self.deferred and first):
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def deferred_to_tick(self):
        """While in this block the first signal waits for the run's next tick."""
        self.deferred = True
        try:
            yield self
        finally:
            self.deferred = False


STOP = Stop()
"""The process's: signals are process-wide."""


@contextlib.contextmanager
def signals_handled():
    """Both signals go to STOP while a command runs; the previous handlers come back after.

    Only the main thread may set handlers (a command called from another thread keeps
    Python's default: Ctrl-C only).
    """
    STOP.signum = None
    if threading.current_thread() is not threading.main_thread():
        yield STOP
        return
    previous = {signum: signal.signal(signum, STOP.handle) for signum in SIGNALS}
    try:
        yield STOP
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
