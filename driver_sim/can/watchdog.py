# SPDX-License-Identifier: Apache-2.0
"""Supervision of a frame stream: a timeout watchdog, a rolling-counter check, a rate meter.

All take the time as an argument (seconds of a monotonic clock), so they are tested
without sleeping and any clock can drive them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from driver_sim.errors import ConfigError

__all__ = ['CounterCheck', 'RateMeter', 'RollingCounter', 'Watchdog']


class Watchdog:
    """Expires when nothing was fed for longer than `timeout_s`; recovers on the next feed.

    Two ways to ask: `expired` judges at the time given; `check`, the call of the loop that
    acts on the verdict (a torque thread, a device period), also knows when that loop was
    itself late. A check that comes more than two `check_period_s` after the previous one
    finds the checker stalled (its thread starved, its process descheduled, a long GIL
    hold), not necessarily the link: frames sent meanwhile may still wait in a receive
    queue of the same process. That check, and those within one `check_period_s` after it
    (a periodic loop's catch-up calls), keep the previous verdict, so the frames get one
    period to be delivered. A single late frame therefore never trips it (the timeout is
    many periods), a stall of the checker does not either, and a dead link trips at
    ``timeout_s`` after its last frame, one check period later if the checker was stalled
    at that moment: bounded by ``timeout_s + stall + check_period_s``.

    Parameters
    ----------
    timeout_s : float
        > 0 [s].
    check_period_s : float, optional
        Period of the loop calling `check` [s]; None: `check` is `expired`.

    Attributes
    ----------
    timeouts : int
        How many times it expired (fresh -> expired transitions).
    recoveries : int
        How many times a feed ended an expiry.
    late_checks : int
        Checks that found the checker stalled (held the verdict).
    """

    def __init__(self, timeout_s: float, *, check_period_s: float | None = None) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            raise ConfigError(f'watchdog timeout_s must be > 0, got {timeout_s!r}')
        if check_period_s is not None and not check_period_s > 0.0:
            raise ConfigError(f'watchdog check_period_s must be > 0, got {check_period_s!r}')
        self.timeout_s = float(timeout_s)
        self.check_period_s = check_period_s
        self._last: float | None = None
        self._expired = True          # nothing seen yet counts as expired, not as a timeout
        self._last_check: float | None = None
        self._hold_until = -math.inf
        self.timeouts = 0
        self.recoveries = 0
        self.late_checks = 0

    @property
    def is_expired(self) -> bool:
        """The state as of the last `feed`, `expired` or `check` call (no clock read)."""
        return self._expired

    @property
    def ever_fed(self) -> bool:
        """Something has been fed at least once."""
        return self._last is not None

    def feed(self, now_s: float) -> bool:
        """Note a frame at `now_s`; returns True if this ended an expiry (a recovery)."""
        recovered = self._expired and self._last is not None
        self._last = now_s
        self._expired = False
        if recovered:
            self.recoveries += 1
        return recovered

    def expired(self, now_s: float) -> bool:
        """Whether it has expired at `now_s` (counts the transition once)."""
        if not self._expired and (self._last is None or now_s - self._last > self.timeout_s):
            self._expired = True
            self.timeouts += 1
        return self._expired

    def check(self, now_s: float) -> bool:
        """`expired`, as the loop acting on it asks: a stalled checker holds the verdict."""
        period = self.check_period_s
        if period is None:
            return self.expired(now_s)
        last, self._last_check = self._last_check, now_s
        if last is not None and now_s - last > 2.0 * period:
            self.late_checks += 1
            self._hold_until = now_s + period
        if now_s < self._hold_until:
            return self._expired
        return self.expired(now_s)

    def age_s(self, now_s: float) -> float:
        """Time since the last feed [s]; inf if never fed."""
        return math.inf if self._last is None else now_s - self._last


@dataclass(frozen=True, slots=True)
class CounterCheck:
    """Verdict on one rolling-counter value.

    Attributes
    ----------
    duplicate : bool
        Same value as the previous frame: a repeated frame, to be dropped.
    lost : int
        Frames missing before this one (0 if in sequence).
    """

    duplicate: bool = False
    lost: int = 0


class RollingCounter:
    """Checks a counter that increments by one per frame modulo `modulo`.

    A jump of ``k`` means ``k - 1`` frames were lost (aliased modulo `modulo`); a repeat is
    a duplicate. `resync` forgets the last value, e.g. after a silence, when the device
    may have restarted.

    Parameters
    ----------
    modulo : int
        2**bits of the counter signal, >= 2.

    Attributes
    ----------
    jumps, lost, duplicates : int
        Running totals.
    """

    def __init__(self, modulo: int) -> None:
        if int(modulo) < 2:
            raise ConfigError(f'counter modulo must be >= 2, got {modulo!r}')
        self.modulo = int(modulo)
        self._last: int | None = None
        self.jumps = self.lost = self.duplicates = 0

    def check(self, value: int) -> CounterCheck:
        """Classify `value` against the previous one and remember it."""
        last, self._last = self._last, int(value) % self.modulo
        if last is None:
            return CounterCheck()
        step = (self._last - last) % self.modulo
        if step == 1:
            return CounterCheck()
        if step == 0:
            self.duplicates += 1
            return CounterCheck(duplicate=True)
        self.jumps += 1
        self.lost += step - 1
        return CounterCheck(lost=step - 1)

    def resync(self) -> None:
        """Accept the next value whatever it is."""
        self._last = None


class RateMeter:
    """Events per second between successive `rate_hz` calls.

    Attributes
    ----------
    count : int
        Events so far.
    """

    def __init__(self) -> None:
        self.count = 0
        self._mark_count = 0
        self._mark_s: float | None = None

    def tick(self, n: int = 1) -> None:
        """Count `n` events."""
        self.count += n

    def rate_hz(self, now_s: float) -> float:
        """Mean rate since the previous call [Hz] (0.0 on the first call)."""
        if self._mark_s is None or now_s <= self._mark_s:
            rate = 0.0
        else:
            rate = (self.count - self._mark_count) / (now_s - self._mark_s)
        self._mark_s, self._mark_count = now_s, self.count
        return rate
