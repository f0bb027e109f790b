# SPDX-License-Identifier: Apache-2.0
"""A node is ready for a trial only with both its road and its start event (no ROS)."""

from __future__ import annotations

import pytest

from driver_sim.sim.trial_readiness import TrialReadiness


@pytest.mark.parametrize('road_first', [True, False])
def test_ready_once_when_both_are_in_whatever_their_order(road_first):
    r = TrialReadiness()
    meta = {'trial_index': 3, 'warmup_s': 2.0, 'speed_mps': 20.0}
    first = r.on_road(3) if road_first else r.on_start(3, meta)
    assert first is False and not r.complete
    assert r.value(3, 'warmup_s', 0.0) == (0.0 if road_first else 2.0)
    assert (r.on_start(3, meta) if road_first else r.on_road(3)) is True
    assert r.complete and r.value(3, 'warmup_s', 0.0) == 2.0
    assert r.on_road(3) is False and r.on_start(3, meta) is False      # announced once


def test_a_new_trial_replaces_the_old_one():
    r = TrialReadiness()
    r.on_road(0)
    r.on_start(0, {'warmup_s': 2.0})
    assert r.on_road(1) is False and not r.complete     # trial 0's start is not trial 1's
    assert r.value(1, 'warmup_s', 0.0) == 0.0 and r.value(0, 'warmup_s', -1.0) == -1.0
    assert r.on_start(1, {'warmup_s': 1.5}) is True and r.value(1, 'warmup_s', 0.0) == 1.5
