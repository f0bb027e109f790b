# SPDX-License-Identifier: Apache-2.0
"""CanBridge without ROS on a real virtual bus; the test plays the wheel device."""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import can
import numpy as np
import pytest
from test_can_link import wait_until

from driver_sim.can.bridge import BridgeParams, CanBridge, PedalSample, WheelSample
from driver_sim.can.link import BusConfig
from driver_sim.can.protocol import CanProtocol, load_protocol
from driver_sim.can.torque_limiter import TorqueLimits
from driver_sim.errors import ConfigError

MAPPING = Path(__file__).resolve().parents[2] / 'params' / 'can' / 'sim_wheel.yaml'


class Harness:
    """A bridge, what it published, and the device's end of the bus."""

    def __init__(self, proto: CanProtocol, **params) -> None:
        channel = f'bridge-{uuid.uuid4().hex[:8]}'
        self.proto = proto
        self.device = can.Bus(interface='virtual', channel=channel)
        self.wheel: list[WheelSample] = []
        self.pedals: list[PedalSample] = []
        self.bridge = CanBridge(proto, BridgeParams(**params),
                                BusConfig(interface='virtual', channel=channel),
                                on_wheel=self.wheel.append, on_pedals=self.pedals.append)
        self.bridge.start()
        self.counter = 0

    def send(self, group: str, values: dict, counter: int | None = None) -> None:
        c = self.counter if counter is None else counter
        self.device.send(self.proto.encode(group, values, counter=c))
        self.counter = c + 1

    def torque_frames(self, duration_s: float) -> list[dict]:
        out, end = [], time.monotonic() + duration_s
        while time.monotonic() < end:
            msg = self.device.recv(0.01)
            if msg is not None:
                d = self.proto.decode(msg.arbitration_id, msg.data)
                out.append({'t': msg.timestamp, **d.values, 'counter': d.counter})
        return out

    def close(self) -> None:
        self.bridge.close()
        self.device.shutdown()


@pytest.fixture(scope='module')
def proto() -> CanProtocol:
    return load_protocol(MAPPING)


@pytest.fixture
def h(proto) -> Iterator[Harness]:
    harness = Harness(proto)
    yield harness
    harness.close()


def test_wheel_and_pedal_frames_come_out_as_si_samples(h):
    for i in range(10):
        h.send('wheel', {'angle': 0.01 * i, 'rate': 0.5, 'motor_torque': -0.2}, counter=i)
        h.send('pedals', {'throttle': 0.25, 'brake': 0.0}, counter=i)
    wait_until(lambda: len(h.wheel) >= 10 and len(h.pedals) >= 10, what='samples')
    fresh = [w for w in h.wheel if not w.stale]
    assert [round(w.angle_rad, 4) for w in fresh[-10:]] == [0.01 * i for i in range(10)]
    assert fresh[-1].rate_radps == pytest.approx(0.5, abs=1e-3)
    assert fresh[-1].motor_torque_nm == pytest.approx(-0.2, abs=1e-3)
    assert [p for p in h.pedals if not p.stale][-1].throttle_ratio == pytest.approx(0.25)


def test_torque_demand_goes_out_at_500_hz_with_a_rolling_counter(h):
    stop = threading.Event()

    def feed() -> None:
        while not stop.is_set():
            h.bridge.set_torque_demand(1.5)
            time.sleep(0.002)

    threading.Thread(target=feed, daemon=True).start()
    try:
        h.torque_frames(0.2)
        frames = h.torque_frames(1.0)
    finally:
        stop.set()
    assert 450 <= len(frames) <= 550
    assert all(f['torque'] == pytest.approx(1.5) and f['enable'] == 1.0 for f in frames[-100:])
    steps = np.diff([f['counter'] for f in frames]) % 256
    assert set(steps) == {1}


def test_no_torque_demand_for_20_ms_sends_zero_and_it_recovers(h):
    for _ in range(50):
        h.bridge.set_torque_demand(2.0)
        time.sleep(0.002)
    t_last = time.time()
    frames = h.torque_frames(0.15)
    last_on = max(i for i, f in enumerate(frames) if f['enable'] == 1.0)
    zero = frames[last_on + 1:]
    assert zero and all(f['torque'] == 0.0 and f['enable'] == 0.0 for f in zero)
    assert 0.015 <= zero[0]['t'] - t_last <= 0.06      # 20 ms watchdog, loaded machine
    assert h.bridge.diagnostics()[2]['torque_timeouts'] == 1
    h.bridge.set_torque_demand(2.0)
    frames = h.torque_frames(0.05)
    assert any(f['enable'] == 1.0 and f['torque'] > 0.0 for f in frames)


def test_torque_is_limited_and_slewed(proto):
    h = Harness(proto, limits=TorqueLimits(max_torque_nm=3.0, max_slew_nmps=100.0),
                torque_timeout_s=1.0)
    try:
        h.bridge.set_torque_demand(50.0)
        frames = h.torque_frames(0.12)
        on = [f for f in frames if f['enable']]
        torques = [f['torque'] for f in on]
        assert max(torques) == pytest.approx(3.0, abs=1e-3)
        assert np.max(np.diff(torques)) <= 100.0 * 0.002 * 5 + 1e-3   # caught-up ticks
        assert torques[0] <= 100.0 * 0.002 * 5 + 1e-3
        reached = next(f['t'] for f in on if f['torque'] >= 3.0 - 1e-3)
        assert reached - on[0]['t'] >= 0.025              # 3 N m at 100 N m/s: 30 ms
    finally:
        h.close()


def test_max_torque_beyond_the_dbc_range_is_refused(proto):
    with pytest.raises(ConfigError, match=r'max_torque_nm 25 exceeds the range \[-20, 20\]'):
        CanBridge(proto, BridgeParams(limits=TorqueLimits(max_torque_nm=25.0)),
                  BusConfig(interface='virtual', channel='unused'), on_wheel=print,
                  on_pedals=print)


def test_silent_wheel_is_published_stale_then_recovers(h):
    h.send('wheel', {'angle': 0.2})
    h.send('pedals', {'throttle': 0.5})
    wait_until(lambda: any(not w.stale for w in h.wheel), what='fresh')
    n = len(h.wheel)
    time.sleep(0.2)
    stale = [w for w in h.wheel[n:] if w.stale]
    assert 3 <= len(stale) <= 12                      # every 20 ms after 20 ms of silence
    assert all(w.angle_rad == pytest.approx(0.2, abs=1e-4) for w in stale)   # held
    assert any(p.stale for p in h.pedals)
    level, message, values = h.bridge.diagnostics()
    assert level == 2 and 'stale' in message and values['wheel_stale']
    h.send('wheel', {'angle': 0.3}, counter=77)      # any counter after a silence
    wait_until(lambda: not h.wheel[-1].stale, what='recovery')
    assert h.bridge.diagnostics()[2]['counter_jumps'] == 0


def test_bad_frames_are_refused_and_counted(h):
    db = h.proto.database
    good = h.proto.encode('wheel', {'angle': 0.1}, counter=0)
    h.device.send(good)
    h.device.send(can.Message(arbitration_id=0x100, data=good.data[:6], is_extended_id=False))
    h.device.send(can.Message(arbitration_id=0x555, data=b'\1\2', is_extended_id=False))
    h.device.send(can.Message(arbitration_id=0x100, is_remote_frame=True, dlc=8,
                              is_extended_id=False))
    too_far = db.get_message_by_name('WHEEL_STATE').encode(
        {'WheelAngle': 5000.0, 'WheelRate': 0.0, 'MotorTorque': 0.0, 'Counter': 1}, strict=False)
    h.device.send(can.Message(arbitration_id=0x100, is_extended_id=False, data=too_far))
    h.send('wheel', {'angle': 0.1}, counter=1)
    h.send('wheel', {'angle': 0.1}, counter=1)       # duplicate
    h.send('wheel', {'angle': 0.1}, counter=5)       # 3 lost
    h.device.send(h.proto.encode('torque', {'torque': 1.0}))   # somebody else's torque
    wait_until(lambda: h.bridge.counts['foreign_frames'] == 1, what='all frames handled')
    c = h.bridge.counts
    assert (c['wrong_length'], c['unknown_id'], c['remote_frames'], c['out_of_range']) == \
        (1, 1, 1, 1)
    assert (c['counter_duplicates'], c['counter_jumps'], c['frames_lost']) == (1, 1, 3)
    assert len([w for w in h.wheel if not w.stale]) == 3     # good, counter 1, counter 5
    level, message, _ = h.bridge.diagnostics()
    assert level == 1 and 'wrong_length +' in message
