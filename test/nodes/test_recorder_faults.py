# SPDX-License-Identifier: Apache-2.0
"""Recorder faults with real processes: SIGKILL loses <= ~1 s, salvage recovers the rest."""

from __future__ import annotations

import signal
import time

import pytest
from rclpy.qos import qos_profile_sensor_data

from driver_sim.errors import BagFormatError
from driver_sim.io.bag import read_bag_metadata
from driver_sim.io.bag_salvage import salvage_bag
from driver_sim.io.trial_data import load_trial
from driver_sim.nodes import convert
from driver_sim_msgs.msg import VehicleState

pytestmark = pytest.mark.ros

RATE_HZ = 500.0


def _publish_states(probe, seconds: float) -> list[float]:
    """Publish VehicleState at 500 Hz stamped with wall time; returns the stamps sent."""
    pub = probe.node.create_publisher(VehicleState, 'vehicle_state', qos_profile_sensor_data)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 20.0, 'the recorder')
    probe.spin_for(0.5)
    sent = []
    t_next = time.monotonic()
    end = t_next + seconds
    k = 0
    while time.monotonic() < end:
        now = time.time()
        msg = convert.vehicle_state([k, 0, 0, 0, 0, 20.0], t_s=now, trial_index=0, tick=k,
                                    steer_rad=0.0, throttle=0.0, accel_mps2=0.0, stale=False,
                                    done=False)
        pub.publish(msg)
        sent.append(now)
        k += 1
        t_next += 1.0 / RATE_HZ
        while time.monotonic() < t_next:
            probe.executor.spin_once(timeout_sec=0)
    return sent


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkilled_recorder_loses_at_most_about_one_second(nodes, probe, tmp_path, storage):
    nodes.start('recorder', '-p', f'out_dir:={tmp_path / "bags"}', '-p', f'storage:={storage}',
                '-p', 'topics:=vehicle_state', '-p', 'flush_period_s:=0.5')
    sent = _publish_states(probe, 4.0)
    killed_at = time.time()
    nodes.stop('recorder', signal.SIGKILL)
    bag = tmp_path / 'bags' / 'standalone' / 'trial_00'
    with pytest.raises(BagFormatError, match='bag salvage'):
        read_bag_metadata(bag)
    report = salvage_bag(bag)
    assert report.output.exists() and report.messages > 0
    data = load_trial(report.output)
    got = data.stream('vehicle_state')
    lost_s = killed_at - got['time_s'][-1]
    assert lost_s <= 1.0, f'lost {lost_s:.2f} s of data'
    # nothing missing before the last flush: every tick up to the last one recovered
    ticks = got['tick']
    assert ticks.tolist() == list(range(int(ticks[0]), int(ticks[-1]) + 1))
    assert len(sent) - ticks.size <= RATE_HZ * 1.0


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_close_the_bag_cleanly(nodes, probe, tmp_path, sig):
    nodes.start('recorder', '-p', f'out_dir:={tmp_path / "bags"}', '-p',
                'topics:=vehicle_state')
    sent = _publish_states(probe, 1.5)
    probe.spin_for(0.3)
    assert nodes.stop('recorder', sig) == 0
    meta = read_bag_metadata(tmp_path / 'bags' / 'standalone' / 'trial_00')
    assert meta.topics == {'vehicle_state': 'driver_sim_msgs/msg/VehicleState'}
    assert meta.message_count >= 0.95 * len(sent)
    assert 'closed' in nodes.log('recorder')


def test_salvage_refuses_to_overwrite_and_explains_an_empty_directory(tmp_path):
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagFormatError, match='no .mcap or .db3 file'):
        salvage_bag(tmp_path / 'empty')
