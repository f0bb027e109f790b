# SPDX-License-Identifier: Apache-2.0
"""A node is ready for a trial only with both its road and its start event (no ROS)."""

from __future__ import annotations

import pytest

from driver_sim.sim.trial_readiness import TrialReadiness
from driver_sim.trial_info import TrialInfo


@pytest.mark.parametrize('road_first', [True, False])
def test_ready_once_when_both_are_in_whatever_their_order(road_first):
    r = TrialReadiness()
    info = TrialInfo(trial_index=3, warmup_s=2.0, speed_mps=20.0)
    first = r.on_road(3) if road_first else r.on_start(info)
    assert first is False and not r.complete
    assert r.info(3) == (None if road_first else info)
    assert (r.on_start(info) if road_first else r.on_road(3)) is True
    assert r.complete and r.info(3) is not None and r.info(3).warmup_s == 2.0
    assert r.on_road(3) is False and r.on_start(info) is False      # announced once


def test_a_new_trial_replaces_the_old_one():
    r = TrialReadiness()
    r.on_road(0)
    r.on_start(TrialInfo(trial_index=0, warmup_s=2.0))
    assert r.on_road(1) is False and not r.complete     # trial 0's start is not trial 1's
    assert r.info(1) is None and r.info(0) is None
    assert r.on_start(TrialInfo(trial_index=1, warmup_s=1.5)) is True
    assert r.info(1) is not None and r.info(1).warmup_s == 1.5
