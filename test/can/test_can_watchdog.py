# SPDX-License-Identifier: Apache-2.0
"""Watchdog, rolling counter and rate meter of a frame stream (explicit time, no sleeping)."""

from __future__ import annotations

import math

import pytest

from driver_sim.can.watchdog import RateMeter, RollingCounter, Watchdog
from driver_sim.errors import ConfigError


def test_watchdog_expires_once_and_recovers_by_itself():
    w = Watchdog(0.02)
    assert w.expired(0.0) and not w.ever_fed and w.timeouts == 0   # never fed: no timeout
    assert not w.feed(1.000)                                       # first feed: no recovery
    assert not w.expired(1.019)
    assert w.expired(1.021) and w.expired(1.5)
    assert w.timeouts == 1
    assert w.feed(1.6) and w.recoveries == 1 and not w.expired(1.61)
    assert w.age_s(1.61) == pytest.approx(0.01)
    assert math.isinf(Watchdog(1.0).age_s(0.0))


def test_a_stalled_checker_gives_the_frames_one_period_but_a_dead_link_still_trips():
    w = Watchdog(0.05, check_period_s=0.002)
    w.feed(0.0)
    assert not w.check(0.002) and not w.check(0.004)
    # the checker itself was stalled 100 ms: that check and its catch-up calls hold ...
    assert not w.check(0.104) and not w.check(0.1041) and w.late_checks == 1
    assert w.timeouts == 0
    w.feed(0.105)                                   # ... the queued frame comes in
    assert not w.check(0.106)
    # a dead link: the first on-time check a period after the stall trips
    assert not w.check(0.3)
    assert w.check(0.302) and w.timeouts == 1
    # on time, it trips at the timeout: 25 missed periods at 500 Hz
    v = Watchdog(0.05, check_period_s=0.002)
    v.feed(0.0)
    checks = [v.check(0.002 * k) for k in range(1, 27)]
    assert checks == [False] * 25 + [True]
    assert Watchdog(0.05).check(1.0)                 # without a period: as expired()


def test_watchdog_needs_a_positive_timeout():
    with pytest.raises(ConfigError, match='timeout_s must be > 0'):
        Watchdog(0.0)


def test_counter_in_sequence_wraps_without_complaint():
    c = RollingCounter(256)
    for v in [*range(250, 256), *range(0, 5)]:
        check = c.check(v)
        assert not check.duplicate and check.lost == 0
    assert (c.jumps, c.lost, c.duplicates) == (0, 0, 0)


def test_counter_jump_counts_the_lost_frames_and_a_repeat_is_a_duplicate():
    c = RollingCounter(256)
    c.check(10)
    assert c.check(14).lost == 3
    assert c.check(14).duplicate
    assert c.check(15).lost == 0
    assert c.check(2).lost == 242          # 15 -> 2 across the wrap
    assert (c.jumps, c.lost, c.duplicates) == (2, 245, 1)


def test_counter_resync_accepts_any_next_value():
    c = RollingCounter(16)
    c.check(3)
    c.resync()
    assert c.check(9).lost == 0 and c.jumps == 0
    with pytest.raises(ConfigError):
        RollingCounter(1)


def test_rate_meter_counts_per_second_between_calls():
    r = RateMeter()
    assert r.rate_hz(0.0) == 0.0
    r.tick(500)
    assert r.rate_hz(1.0) == pytest.approx(500.0)
    r.tick(250)
    assert r.rate_hz(2.0) == pytest.approx(250.0)
    assert r.count == 750
