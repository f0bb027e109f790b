# SPDX-License-Identifier: Apache-2.0
"""A TrialInfo crosses a TrialEvent message and comes back the same (message classes only)."""

from __future__ import annotations

import dataclasses

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from driver_sim.errors import ConfigError
from driver_sim.nodes import convert
from driver_sim.trial_info import TrialInfo
from driver_sim_msgs.msg import TrialEvent


def test_a_trial_event_carries_its_trial_info_both_ways():
    info = TrialInfo(run_id='r', session='s', trial_index=2, track=3, speed_mps=25.0,
                     warmup_s=2.0, time_limit_s=160.0, start_time_s=41.000000001,
                     road={'kind': 'random', 'seed': 7}, road_seed=7)
    msg = convert.trial_event(info, event='end')
    assert (msg.session, msg.trial_index, msg.event) == ('s', 2, 'end')
    assert (msg.speed_mps, msg.warmup_s) == (25.0, 2.0)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (41, 1)
    back = convert.trial_from_msg(deserialize_message(serialize_message(msg), TrialEvent))
    assert back == dataclasses.replace(info, event='end')


def test_a_trial_event_with_unknown_metadata_is_refused_naming_the_key():
    msg = convert.trial_event(TrialInfo(trial_index=1), event='start')
    msg.metadata_json = '{"speed": 20.0}'
    with pytest.raises(ConfigError, match=r"trial event 'start' of trial 1 metadata_json: "
                                          r"unknown key 'speed'"):
        convert.trial_from_msg(msg)
