# SPDX-License-Identifier: Apache-2.0
"""can_bridge in process on a real python-can virtual bus; the test plays the device.

Every fault the bridge must survive is provoked here and must show on /diagnostics.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import can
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


def test_wheel_frames_become_steer_cmd_pedals_and_wheel_state_at_frame_rate(probe, channel,
                                                                          device, diags):
    steer = probe.collect(SteerCommand, 'steer_cmd', SENSOR)
    pedals = probe.collect(Pedals, 'pedals', SENSOR)
    wheel = probe.collect(WheelState, 'wheel_state', SENSOR)
    node = bridge(probe, channel)
    try:
        device.start()
        probe.spin_until(lambda: len(steer) > 50, 10.0, 'steer_cmd')
        n0, k0 = len(steer), device.counter
        probe.spin_for(1.0)
        frames = device.counter - k0
        fresh = [m for m in steer[n0:] if not m.stale]
        assert 0.9 * frames <= len(fresh) <= 1.05 * frames
        assert all(m.source == SteerCommand.SOURCE_HUMAN for m in steer)
        sent = {round(a, 7) for a in device.sent}
        assert all(round(m.steer_wheel_angle_rad, 7) in sent for m in fresh)
        assert fresh[-1].steer_wheel_rate_radps == pytest.approx(0.25, abs=1e-3)
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in fresh]
        assert all(b >= a for a, b in zip(stamps, stamps[1:]))
        assert pedals[-1].throttle_ratio == pytest.approx(0.3) and not pedals[-1].stale
        assert pedals[-1].brake_ratio == pytest.approx(0.1)
        assert not wheel[-1].stale and wheel[-1].status == 0
        assert len({w.counter for w in wheel}) > 200              # the rolling counter
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'wheel_hz') > 0, 5.0, 'diag')
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'wheel_frames') > 300, 5.0,
                         'diagnostics after a full period')
        assert 450.0 <= diag_value(diags, 'can_bridge', 'wheel_hz') <= 550.0
        assert diag(diags, 'can_bridge')[0] == 0
    finally:
        _remove(probe, node)


def test_torque_demand_is_limited_sent_at_500_hz_and_zeroed_without_demand(probe, channel,
                                                                          device, diags):
    node = bridge(probe, channel, max_torque_nm=5.0)
    pub = TorquePublisher(probe, 30.0)
    try:
        probe.spin_for(0.3)
        device.drain()
        t_a = time.time()
        probe.spin_for(1.2)                               # frames queue up on the bus
        stream = [f for f in device.torque_frames(0.05) if t_a <= f['t'] < t_a + 1.0]
        assert 450 <= len(stream) <= 550
        assert all(f['torque'] == pytest.approx(5.0) and f['enable'] == 1.0
                   for f in stream[10:])
        pub.stop()
        t_stop = time.time()
        after: list[dict] = []
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            after += device.torque_frames(0.01)
        zero = [f for f in after if f['enable'] == 0.0]
        assert zero and zero[0]['t'] - t_stop < 0.1 and after[-1]['torque'] == 0.0
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'torque_timeouts') >= 1,
                         5.0, 'torque watchdog on /diagnostics')
        assert diag_value(diags, 'can_bridge', 'torque_saturated') > 0
        pub = TorquePublisher(probe, 1.0)                 # recovers by itself
        probe.spin_for(0.2)
        device.drain()
        probe.spin_for(0.05)
        assert device.torque_frames(0.02)[-1]['torque'] == pytest.approx(1.0)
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
        probe.spin_until(lambda: any(m.stale for m in steer[n:]), 5.0, 'stale steer_cmd')
        probe.spin_for(0.3)
        stale = [m for m in steer[n:] if m.stale]
        assert stale and all(m.steer_wheel_angle_rad == pytest.approx(0.123, abs=1e-4)
                             for m in stale)
        assert any(p.stale for p in pedals)
        probe.spin_until(lambda: diag(diags, 'can_bridge') is not None
                         and diag(diags, 'can_bridge')[0] == 2, 5.0, 'ERROR on /diagnostics')
        assert 'stale' in diag(diags, 'can_bridge')[1]
        assert diag_value(diags, 'can_bridge', 'wheel_timeouts') >= 1
        device.start()                                   # back, with its counter going on
        n = len(steer)
        probe.spin_until(lambda: len(steer) > n + 50 and not steer[-1].stale, 5.0, 'recovery')
        probe.spin_until(lambda: diag(diags, 'can_bridge')[0] == 0, 5.0, 'OK again')
    finally:
        _remove(probe, node)


def test_malformed_frames_are_refused_counted_and_shown(probe, channel, device, diags):
    steer = probe.collect(SteerCommand, 'steer_cmd', SENSOR)
    node = bridge(probe, channel)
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
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'frames_lost') == 8, 5.0,
                         'the counts on /diagnostics')
        _, message, v = diag(diags, 'can_bridge')
        assert (v['wrong_length'], v['unknown_id'], v['out_of_range'], v['counter_duplicates'],
                v['counter_jumps']) == ('1', '1', '1', '1', '1')
        assert diag(diags, 'can_bridge')[0] in (1, 2)    # WARN (or ERROR: stale by now)
        fresh = [m.steer_wheel_angle_rad for m in steer if not m.stale]
        assert [round(a, 4) for a in fresh] == [0.1, 0.1, 0.2]
        device.start()                                   # and it still works
        n = len(steer)
        probe.spin_until(lambda: len(steer) > n + 20, 5.0, 'frames after the bad ones')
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
                         and diag_value(diags, 'can_bridge', 'send_retries') >= 2, 5.0,
                         'bus errors and send retries on /diagnostics')
        assert diag_value(diags, 'can_bridge', 'reopens') == 0
        assert diag_value(diags, 'can_bridge', 'send_failures') == 0   # retries got through
        plan.unplugged = True                             # the adapter is pulled out
        probe.spin_until(lambda: diag(diags, 'can_bridge')[0] == 2
                         and 'bus down' in diag(diags, 'can_bridge')[1], 5.0, 'bus down')
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'open_failures') >= 1, 5.0,
                         'failed reopen attempts')
        plan.unplugged = False                            # and plugged in again
        n = len(steer)
        probe.spin_until(lambda: len(steer) > n + 50 and not steer[-1].stale, 5.0,
                         'frames after the reopen')
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'reopens') >= 1, 5.0,
                         'reopens on /diagnostics')
        assert device.torque_frames(0.05)                 # torque flows again too
    finally:
        pub.stop()
        _remove(probe, node)


def test_full_transmit_queue_is_retried_and_counted(probe, channel, device, diags):
    node = bridge(probe, channel)
    stuck = can.Bus(interface='virtual', channel=channel, rx_queue_size=1)   # never read
    try:
        probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'send_failures') > 0, 5.0,
                         'send failures on /diagnostics')
        assert diag_value(diags, 'can_bridge', 'send_retries') >= 3
        assert diag(diags, 'can_bridge')[0] >= 1
        stuck.shutdown()                                  # room again
        probe.spin_for(1.2)
        failed = diag_value(diags, 'can_bridge', 'send_failures')
        probe.spin_for(1.2)
        assert diag_value(diags, 'can_bridge', 'send_failures') == failed
        assert device.torque_frames(0.05)
    finally:
        if not stuck._is_shutdown:
            stuck.shutdown()
        _remove(probe, node)
