# SPDX-License-Identifier: Apache-2.0
"""Torque sent to the motor: magnitude limit, slew limit, release to zero."""

from __future__ import annotations

import math

import pytest

from driver_sim.can.torque_limiter import TorqueLimiter, TorqueLimits
from driver_sim.errors import ConfigError


def test_demand_is_clipped_to_the_torque_limit_after_slewing_up():
    lim = TorqueLimiter(TorqueLimits(max_torque_nm=5.0, max_slew_nmps=100.0))
    out = [lim.step(50.0, 0.002) for _ in range(40)]
    assert out[0] == pytest.approx(0.2)                 # 100 N m/s * 2 ms
    assert out[24] == pytest.approx(5.0)                # 25 steps to reach 5 N m
    assert max(out) == pytest.approx(5.0)
    assert lim.saturated == 40 and lim.slewed == 24


def test_small_changes_pass_through_unchanged():
    lim = TorqueLimiter(TorqueLimits(max_torque_nm=5.0, max_slew_nmps=100.0))
    assert lim.step(0.1, 0.002) == pytest.approx(0.1)
    assert lim.step(-0.05, 0.002) == pytest.approx(-0.05)
    assert lim.saturated == lim.slewed == 0


def test_release_drops_to_zero_at_once_and_the_next_demand_ramps():
    lim = TorqueLimiter(TorqueLimits(max_torque_nm=5.0, max_slew_nmps=100.0))
    for _ in range(100):
        lim.step(4.0, 0.002)
    assert lim.release() == 0.0 and lim.output_nm == 0.0
    assert lim.step(4.0, 0.002) == pytest.approx(0.2)


def test_nan_demand_counts_as_zero():
    lim = TorqueLimiter(TorqueLimits())
    assert lim.step(math.nan, 0.002) == 0.0


@pytest.mark.parametrize('kwargs', [{'max_torque_nm': 0.0}, {'max_torque_nm': math.inf},
                                    {'max_slew_nmps': -1.0}])
def test_limits_must_be_positive(kwargs):
    with pytest.raises(ConfigError, match='must be'):
        TorqueLimits(**kwargs)
