# SPDX-License-Identifier: Apache-2.0
"""The fixed-rate thread: its mean rate, and a callback that raises does not stop it."""

from __future__ import annotations

import time

import numpy as np
import pytest

from driver_sim.can.periodic import PeriodicThread
from driver_sim.errors import ConfigError


def test_500_hz_on_absolute_deadlines():
    calls: list[float] = []
    loop = PeriodicThread(0.002, calls.append, name='test-500hz')
    loop.start()
    time.sleep(1.0)
    loop.stop()
    assert 475 <= len(calls) <= 525                      # 5 %, a loaded 2-core machine
    assert np.median(np.diff(calls)) == pytest.approx(0.002, abs=2e-4)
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
    time.sleep(0.2)
    loop.stop()
    assert n['calls'] > 10 and loop.errors >= 5 and len(seen) == loop.errors


def test_period_must_be_positive():
    with pytest.raises(ConfigError, match='period_s must be > 0'):
        PeriodicThread(0.0, print, name='x')
