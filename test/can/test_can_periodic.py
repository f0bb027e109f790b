# SPDX-License-Identifier: Apache-2.0
"""The fixed-rate thread: its rate (a smoke test), and a callback that raises does not stop
it."""

from __future__ import annotations

import time

import numpy as np
import pytest
from test_can_link import wait_until

from driver_sim.can.periodic import PeriodicThread
from driver_sim.errors import ConfigError


def test_500_hz_on_absolute_deadlines():
    """A real-time smoke test: >= 50 % of 500 Hz over 1 s on a loaded 2-core machine, never
    a burst beyond the catch-up limit (the rate itself: bench/can_latency.py)."""
    calls: list[float] = []
    loop = PeriodicThread(0.002, calls.append, name='test-500hz')
    t0 = time.monotonic()
    loop.start()
    wait_until(lambda: time.monotonic() - t0 >= 1.0, 5.0, 'a second')   # measures a second
    loop.stop()
    span = calls[-1] - calls[0]
    assert 250 <= len(calls) <= span / 0.002 + 1 + 5             # + the catch-up
    assert np.all(np.diff(calls) >= 0.0)
    assert not loop.running


def test_a_raising_callback_is_counted_and_the_loop_goes_on():
    seen: list[BaseException] = []
    n = {'calls': 0}

    def tick(_now: float) -> None:
        n['calls'] += 1
        if n['calls'] % 2:
            raise RuntimeError('boom')

    def bad_handler(err: BaseException) -> None:
        seen.append(err)
        raise ValueError('the error handler fails too')

    loop = PeriodicThread(0.005, tick, name='test-raise', on_error=bad_handler)
    loop.start()
    wait_until(lambda: n['calls'] > 10, 10.0, 'ten calls')
    loop.stop()
    assert loop.errors >= 5 and len(seen) == loop.errors and loop.ticks == n['calls']


def test_period_must_be_positive():
    with pytest.raises(ConfigError, match='period_s must be > 0'):
        PeriodicThread(0.0, print, name='x')
