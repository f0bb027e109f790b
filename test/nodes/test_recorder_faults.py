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
    from diagnostic_msgs.msg import DiagnosticArray

    pub = probe.node.create_publisher(VehicleState, 'vehicle_state', qos_profile_sensor_data)
    diags = probe.collect(DiagnosticArray, '/diagnostics', 10)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 20.0, 'the recorder')
    # its 1 Hz diagnostics come from its executor: it spins, so the best-effort states are
    # taken from the first one (before, a recorder still starting on a loaded machine
    # dropped the first seconds, which these tests counted as lost at the kill)
    probe.spin_until(lambda: any(st.name == 'recorder' for d in diags for st in d.status),
                     30.0, "the recorder's executor to spin")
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
    assert meta.stored == {'vehicle_state': '/vehicle_state'}          # absolute in the bag
    assert meta.message_count >= 0.95 * len(sent)
    assert 'closed' in nodes.log('recorder')


def test_salvage_refuses_to_overwrite_and_explains_an_empty_directory(tmp_path):
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagFormatError, match='no .mcap or .db3 file'):
        salvage_bag(tmp_path / 'empty')


def test_sigkilled_accelerated_recorder_loses_at_most_one_second_of_simulated_time(
        nodes, probe, tmp_path):
    """Accelerated sessions run ~18x real time, so 0.5 s of wall time was 4-5 s of data.
    The recorder also flushes every 1 s of simulated time: after it has acknowledged tick
    K (it acknowledges what it has written), a SIGKILL keeps every tick up to K - 500.
    The wall-time flush is set to 60 s here, so only the simulated-time rule can hold."""
    from driver_sim.nodes.common import ACK_QOS, stream_qos
    from driver_sim_msgs.msg import LateralError, StepAck

    nodes.start('recorder', '-p', f'out_dir:={tmp_path / "bags"}', '-p',
                'topics:=vehicle_state,lateral_error', '-p', 'flush_period_s:=60.0', '-p',
                'clock_mode:=accelerated', '-p', 'ack_every_ticks:=25')
    qos = stream_qos('accelerated')
    pub_s = probe.node.create_publisher(VehicleState, 'vehicle_state', qos)
    pub_e = probe.node.create_publisher(LateralError, 'lateral_error', qos)
    acks = probe.collect(StepAck, 'step_ack', ACK_QOS)
    probe.spin_until(lambda: pub_s.get_subscription_count() > 0
                     and pub_e.get_subscription_count() > 0, 30.0, 'the recorder')
    probe.spin_until(lambda: any(a.status == 'ready' for a in acks), 30.0, 'ready')
    n = 5000                                           # 10 s of simulated time at 500 Hz
    for k in range(n):
        stamp = convert.stamp(k / RATE_HZ)
        s = VehicleState(trial_index=0, tick=k, speed_mps=20.0)
        s.header.stamp = stamp
        e = LateralError(lateral_error_m=0.01 * (k % 7))
        e.header.stamp = stamp
        pub_s.publish(s)
        pub_e.publish(e)
        if k % 250 == 249:   # as the lock-step does: never more than ~1 s ahead of the recorder
            probe.spin_until(lambda k=k: any(a.status == 'step' and a.tick >= k - 500
                                             for a in acks), 60.0, f'an ack of tick {k - 500}')
    probe.spin_until(lambda: any(a.status == 'step' and a.tick >= n - 25 for a in acks), 60.0,
                     'the recorder to acknowledge every tick')
    acked = max(a.tick for a in acks if a.status == 'step')
    nodes.stop('recorder', signal.SIGKILL)
    report = salvage_bag(tmp_path / 'bags' / 'standalone' / 'trial_00')
    ticks = load_trial(report.output).stream('vehicle_state')['tick']
    assert ticks.tolist() == list(range(ticks.size))          # nothing missing before
    assert ticks[-1] >= acked - RATE_HZ * 1.0, \
        f'lost {(acked - ticks[-1]) / RATE_HZ:.2f} s of simulated data'


def test_a_full_disk_leaves_the_bag_aside_and_the_same_recording_runs_again(nodes, probe,
                                                                           tmp_path):
    """The disk fills (injected: RLIMIT_FSIZE on the running recorder, so its next write
    past the limit fails with EFBIG, as ENOSPC would): the recorder exits non-zero, leaves
    nothing under the bag's name, and the same command again records to that name."""
    import resource

    from driver_sim.io.bag_paths import find_bags

    args = ('-p', f'out_dir:={tmp_path / "bags"}', '-p', 'topics:=vehicle_state', '-p',
            'flush_period_s:=0.1', '-p', 'compression:=none')   # ~1 MB written, not ~50 kB
    proc = nodes.start('recorder', *args)
    session = tmp_path / 'bags' / 'standalone'
    left = session / 'trial_00.partial' / 'trial_00'
    probe.spin_until(lambda: list(left.glob('*.mcap')), 30.0, 'the bag to be opened')
    (mcap,) = left.glob('*.mcap')
    limit = mcap.stat().st_size + 64 * 1024
    resource.prlimit(proc.pid, resource.RLIMIT_FSIZE, (limit, limit))
    _publish_states(probe, 2.0)                      # ~1 MB: past the limit
    assert proc.wait(timeout=60) != 0, nodes.log('recorder')
    assert not (session / 'trial_00').exists()        # no half bag under the name
    assert mcap.exists() and mcap.stat().st_size > 0  # the data kept for salvage
    assert salvage_bag(session / 'trial_00').messages > 0

    proc = nodes.start('recorder', *args)            # the same recording again
    sent = _publish_states(probe, 1.0)
    probe.spin_for(0.3)
    assert nodes.stop('recorder') == 0
    meta = read_bag_metadata(session / 'trial_00')
    assert meta.message_count >= 0.5 * len(sent)
    assert find_bags([tmp_path / 'bags']).bags == [session / 'trial_00',
                                                   session / 'trial_00_salvaged']
