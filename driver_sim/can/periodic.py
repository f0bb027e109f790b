# SPDX-License-Identifier: Apache-2.0
"""A fixed-rate loop on its own thread, on absolute deadlines (no drift, no bursts).

The k-th call is due at ``t0 + k * period``. Late calls run at once, so a short hiccup
(a busy machine, the GIL) is caught up and the mean rate stays exact; calls more than
``max_catch_up`` periods late are skipped (counted as overruns) rather than sent in a
long burst. An exception in the callback is counted and handed to `on_error`; the loop
goes on.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable

from driver_sim.errors import ConfigError

__all__ = ['PeriodicThread']


class PeriodicThread:
    """Call `callback(now_s)` every `period_s` seconds of ``time.monotonic``.

    Parameters
    ----------
    period_s : float
        > 0 [s] (0.002 for 500 Hz).
    callback : callable
        Called with the monotonic time of the call.
    name : str
        Thread name.
    on_error : callable, optional
        Called with an exception raised by `callback`.
    max_catch_up : int, optional
        Most overdue calls run back to back after a hiccup.

    Attributes
    ----------
    ticks, overruns, errors : int
        Calls made, calls skipped for lateness, callback exceptions.
    """

    def __init__(self, period_s: float, callback: Callable[[float], None], *, name: str,
                 on_error: Callable[[BaseException], None] | None = None,
                 max_catch_up: int = 5) -> None:
        if not period_s > 0.0:
            raise ConfigError(f'period_s must be > 0, got {period_s!r}')
        self.period_s = float(period_s)
        self._max_late_s = max(int(max_catch_up), 1) * self.period_s
        self._callback, self._on_error = callback, on_error
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.ticks = self.overruns = self.errors = 0

    def start(self) -> None:
        """Start the thread."""
        self._thread.start()

    def stop(self, timeout_s: float = 1.0) -> None:
        """Stop and join the thread."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        """The thread is alive."""
        return self._thread.is_alive()

    def _run(self) -> None:
        due = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now < due:
                self._stop.wait(due - now)
                continue
            try:
                self._callback(now)
            except Exception as err:   # never let the loop die
                self.errors += 1
                if self._on_error is not None:
                    with contextlib.suppress(Exception):
                        self._on_error(err)
            self.ticks += 1
            due += self.period_s
            late = time.monotonic() - due
            if late > self._max_late_s:
                skipped = int((late - self._max_late_s) / self.period_s) + 1
                self.overruns += skipped
                due += skipped * self.period_s
