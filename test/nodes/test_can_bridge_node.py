# SPDX-License-Identifier: Apache-2.0
"""can_bridge in process on a real python-can virtual bus; the test plays the device.

Every fault the bridge must survive is provoked here and must show on /diagnostics.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import can
import numpy as np
import pytest
from can_helpers import ScriptedDevice, bridge, diag, diag_value, new_channel, protocol
from can_helpers import remove_node as _remove
from diagnostic_msgs.msg import DiagnosticArray

from driver_sim.can.fault_injection import FaultPlan, faulty_bus_factory
from driver_sim.nodes.common import stream_qos
from driver_sim_msgs.msg import Pedals, SteerCommand, TorqueDemand, WheelState

pytestmark = pytest.mark.ros
SENSOR = stream_qos('realtime')      # best effort, deep enough for a busy test


@pytest.fixture
def channel() -> str:
    return new_channel()


@pytest.fixture
def device(channel: str) -> Iterator[ScriptedDevice]:
    d = ScriptedDevice(channel, protocol())
    yield d
    d.close()


@pytest.fixture
def diags(probe) -> list[DiagnosticArray]:
    return probe.collect(DiagnosticArray, '/diagnostics', 50)


class TorquePublisher:
    """torque_demand at ~500 Hz from a thread, as vehicle_dynamics does."""

    def __init__(self, probe, torque_nm: float) -> None:
        self.pub = probe.node.create_publisher(TorqueDemand, 'torque_demand', SENSOR)
        self.torque_nm = torque_nm
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.pub.publish(TorqueDemand(column_torque_nm=self.torque_nm))
            time.sleep(0.002)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()


def _in_order(received: list[float], sent: list[float]) -> bool:
    """`received` is `sent` with some left out (best effort), nothing repeated or reordered."""
    it = iter(sent)
    return all(any(r == x for x in it) for r in received)


def test_every_wheel_frame_becomes_steer_cmd_pedals_and_wheel_state_in_order(probe, channel,
                                                                           device, diags):
    """What the bridge guarantees: each good frame handled once, in order, published as it
    came. Not the rate: the test's sender is paced by this host's scheduler (the frame rate
    of the real path is measured by bench/can_latency.py)."""
    steer = probe.collect(SteerCommand, 'steer_cmd', SENSOR)
    pedals = probe.collect(Pedals, 'pedals', SENSOR)
    wheel = probe.collect(WheelState, 'wheel_state', SENSOR)
    node = bridge(probe, channel, wheel_timeout_s=0.5)   # a stalled sender is not the subject
    n = 400
    try:
        device.start(period_s=0.005, count=n)
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'wheel_frames') > 50, 10.0,
                         '/diagnostics while the wheel sends')
        assert diag(diags, 'can_bridge')[0] == 0
        probe.spin_until(lambda: not device.sending, 60.0, f'the device sending {n} frames')
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'wheel_frames') == n
                         and diag_value(diags, 'can_bridge', 'pedals_frames') == n, 10.0,
                         f'all {n} frames counted on /diagnostics')
        probe.spin_until(lambda: any(m.stale for m in steer), 10.0, 'the silence after them')
    finally:
        _remove(probe, node)
    fresh = [m for m in steer if not m.stale]
    sent = [round(a, 7) for a in device.sent]
    assert len(set(sent)) == n                       # every frame's angle is recognisable
    got = [round(m.steer_wheel_angle_rad, 7) for m in fresh]
    # every frame handled: the counts above; on the way to the probe best effort may drop
    # some on a loaded machine (the probe shares this process with the bridge)
    assert _in_order(got, sent) and len(got) >= 0.5 * n
    assert all(m.source == SteerCommand.SOURCE_HUMAN for m in steer)
    assert fresh[-1].steer_wheel_rate_radps == pytest.approx(0.25, abs=1e-3)
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in fresh]
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))
    counters = [w.counter for w in wheel if not w.stale]             # the rolling counter
    assert _in_order(counters, [k % 256 for k in range(n)]) and len(counters) >= 0.5 * n
    fresh_pedals = [p for p in pedals if not p.stale]
    assert len(fresh_pedals) >= 0.5 * n
    assert fresh_pedals[-1].throttle_ratio == pytest.approx(0.3)
    assert fresh_pedals[-1].brake_ratio == pytest.approx(0.1)
    assert all(w.status == 0 for w in wheel)


def _frames_until(device: ScriptedDevice, cond, timeout_s: float, what: str) -> list[dict]:
    """Torque frames received until `cond(frames)` holds (a wait, not a measurement)."""
    frames: list[dict] = []
    end = time.monotonic() + timeout_s
    while not cond(frames):
        assert time.monotonic() < end, f'timed out after {timeout_s} s: {what}'
        frames += device.torque_frames(0.01)
    return frames


def test_torque_demand_is_limited_sent_periodically_and_zeroed_without_demand(probe, channel,
                                                                             device, diags):
    """A real-time smoke test: the torque thread runs at >= 50 % of its 500 Hz on a loaded
    2-core machine (the exact period and watchdog logic: test/can/test_can_bridge.py)."""
    node = bridge(probe, channel, max_torque_nm=5.0)
    pub = TorquePublisher(probe, 30.0)
    try:
        _frames_until(device, lambda fs: any(f['enable'] == 1.0 for f in fs), 10.0,
                      'a torque frame with the demand')
        device.drain()
        t_a = time.time()
        probe.spin_for(1.2)                               # frames queue up on the bus
        stream = [f for f in device.torque_frames(0.05) if t_a <= f['t'] < t_a + 1.0]
        assert 250 <= len(stream) <= 550
        assert set(np.diff([f['counter'] for f in stream]) % 256) == {1}
        limited = [f['torque'] for f in stream if f['enable'] == 1.0]
        # limited to 5 N m (below it only while slewing up after a stall of the demand)
        assert limited and max(limited) == pytest.approx(5.0) and limited.count(5.0) > 100
        pub.stop()
        after = _frames_until(device, lambda fs: len(fs) >= 20
                              and all(f['enable'] == 0.0 for f in fs[-20:]), 10.0,
                              'zero torque with enable clear once the demand stopped')
        assert all(f['torque'] == 0.0 for f in after if f['enable'] == 0.0)
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'torque_timeouts') >= 1,
                         20.0, 'torque watchdog on /diagnostics')
        assert diag_value(diags, 'can_bridge', 'torque_saturated') > 0
        pub = TorquePublisher(probe, 1.0)                 # recovers by itself
        _frames_until(device, lambda fs: len(fs) > 20 and fs[-1]['enable'] == 1.0
                      and fs[-1]['torque'] == pytest.approx(1.0), 10.0, 'the new demand')
    finally:
        pub.stop()
        _remove(probe, node)


def test_silent_wheel_is_published_stale_and_recovers(probe, channel, device, diags):
    steer = probe.collect(SteerCommand, 'steer_cmd', SENSOR)
    pedals = probe.collect(Pedals, 'pedals', SENSOR)
    node = bridge(probe, channel)
    device.angle = lambda k: 0.123
    try:
        device.start()
        probe.spin_until(lambda: len(steer) > 100, 10.0, 'fresh steer_cmd')
        device.stop()                                    # the wheel falls silent
        n = len(steer)
        probe.spin_until(lambda: sum(m.stale for m in steer[n:]) >= 5, 20.0,
                         'stale steer_cmd republished')
        stale = [m for m in steer[n:] if m.stale]
        assert stale and all(m.steer_wheel_angle_rad == pytest.approx(0.123, abs=1e-4)
                             for m in stale)
        assert any(p.stale for p in pedals)
        probe.spin_until(lambda: diag(diags, 'can_bridge') is not None
                         and diag(diags, 'can_bridge')[0] == 2, 20.0, 'ERROR on /diagnostics')
        assert 'stale' in diag(diags, 'can_bridge')[1]
        assert diag_value(diags, 'can_bridge', 'wheel_timeouts') >= 1
        device.start()                                   # back, with its counter going on
        n = len(steer)
        probe.spin_until(lambda: len(steer) > n + 50 and not steer[-1].stale, 20.0, 'recovery')
        probe.spin_until(lambda: diag(diags, 'can_bridge')[0] == 0, 20.0, 'OK again')
    finally:
        _remove(probe, node)


def test_malformed_frames_are_refused_counted_and_shown(probe, channel, device, diags):
    steer = probe.collect(SteerCommand, 'steer_cmd', SENSOR)
    # a stall of this host between two of the frames below must not resync the counter
    node = bridge(probe, channel, wheel_timeout_s=5.0)
    proto = device.proto
    try:
        device.send('wheel', {'angle': 0.1}, counter=0)
        good = proto.encode('wheel', {'angle': 0.1}, counter=1)
        device.bus.send(can.Message(arbitration_id=good.arbitration_id, data=good.data[:3],
                                    is_extended_id=False))               # wrong length
        device.bus.send(can.Message(arbitration_id=0x321, data=b'\0' * 8,
                                    is_extended_id=False))               # unknown id
        raw = proto.database.get_message_by_name('WHEEL_STATE').encode(
            {'WheelAngle': 0.0, 'WheelRate': 3100.0, 'MotorTorque': 0.0, 'Counter': 1},
            strict=False)
        device.bus.send(can.Message(arbitration_id=0x100, data=raw, is_extended_id=False))
        device.send('wheel', {'angle': 0.1}, counter=1)
        device.send('wheel', {'angle': 0.1}, counter=1)                  # duplicate
        device.send('wheel', {'angle': 0.2}, counter=10)                 # 8 lost
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'frames_lost') == 8, 30.0,
                         'the counts on /diagnostics')
        _, message, v = diag(diags, 'can_bridge')
        assert (v['wrong_length'], v['unknown_id'], v['out_of_range'], v['counter_duplicates'],
                v['counter_jumps']) == ('1', '1', '1', '1', '1')
        assert diag(diags, 'can_bridge')[0] in (1, 2)    # WARN (or ERROR: stale by now)
        fresh = [m.steer_wheel_angle_rad for m in steer if not m.stale]
        assert [round(a, 4) for a in fresh] == [0.1, 0.1, 0.2]
        device.start()                                   # and it still works
        n = len(steer)
        probe.spin_until(lambda: len(steer) > n + 20, 20.0, 'frames after the bad ones')
    finally:
        _remove(probe, node)


def test_interface_exceptions_send_failures_and_unplugging_are_survived(probe, channel,
                                                                        device, diags):
    steer = probe.collect(SteerCommand, 'steer_cmd', SENSOR)
    plan = FaultPlan()
    node = bridge(probe, channel, bus_factory=faulty_bus_factory(plan), reopen_backoff_s=0.02,
                  reopen_backoff_max_s=0.1)
    pub = TorquePublisher(probe, 0.5)
    try:
        device.start()
        probe.spin_until(lambda: len(steer) > 50, 10.0, 'steer_cmd')
        plan.recv_errors = 2                              # a driver hiccup
        plan.send_errors = 2                              # buffer full twice: retried
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'bus_errors') >= 2
                         and diag_value(diags, 'can_bridge', 'send_retries') >= 2, 20.0,
                         'bus errors and send retries on /diagnostics')
        assert diag_value(diags, 'can_bridge', 'reopens') == 0
        assert diag_value(diags, 'can_bridge', 'send_failures') == 0   # retries got through
        plan.unplugged = True                             # the adapter is pulled out
        probe.spin_until(lambda: diag(diags, 'can_bridge')[0] == 2
                         and 'bus down' in diag(diags, 'can_bridge')[1], 20.0, 'bus down')
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'open_failures') >= 1, 20.0,
                         'failed reopen attempts')
        plan.unplugged = False                            # and plugged in again
        n = len(steer)
        probe.spin_until(lambda: len(steer) > n + 50 and not steer[-1].stale, 20.0,
                         'frames after the reopen')
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'reopens') >= 1, 20.0,
                         'reopens on /diagnostics')
        assert device.torque_frames(0.05)                 # torque flows again too
    finally:
        pub.stop()
        _remove(probe, node)


def _next_reports(probe, diags: list[DiagnosticArray], n: int) -> None:
    """Wait for `n` more can_bridge reports on /diagnostics (1 Hz)."""
    def count() -> int:
        return sum(any(st.name == 'can_bridge' for st in a.status) for a in diags)
    k = count()
    probe.spin_until(lambda: count() >= k + n, 10.0 * n, f'{n} more /diagnostics reports')


def test_full_transmit_queue_is_retried_and_counted(probe, channel, device, diags):
    node = bridge(probe, channel)
    stuck = can.Bus(interface='virtual', channel=channel, rx_queue_size=1)   # never read
    try:
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'send_failures') > 0, 20.0,
                         'send failures on /diagnostics')
        assert diag_value(diags, 'can_bridge', 'send_retries') >= 3
        assert diag(diags, 'can_bridge')[0] >= 1
        stuck.shutdown()                                  # room again
        _next_reports(probe, diags, 2)                    # the first may hold the last ones
        failed = diag_value(diags, 'can_bridge', 'send_failures')
        _next_reports(probe, diags, 2)
        assert diag_value(diags, 'can_bridge', 'send_failures') == failed
        assert device.torque_frames(0.05)
    finally:
        if not stuck._is_shutdown:
            stuck.shutdown()
        _remove(probe, node)
