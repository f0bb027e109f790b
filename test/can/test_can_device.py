# SPDX-License-Identifier: Apache-2.0
"""The emulated wheel device on a real virtual bus; the test plays the host.

The device runs on the test's clock (no device thread; each period a `tick`), so the
mechanics, the heartbeat and the torque watchdog are exact whatever the machine's load.
One smoke test runs the real 500 Hz thread."""

from __future__ import annotations

import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import can
import numpy as np
import pytest
from test_can_link import wait_until

from driver_sim.can.device import DeviceParams, WheelDevice
from driver_sim.can.emulator import ColumnParams, HandParams, WheelEmulator
from driver_sim.can.link import BusConfig
from driver_sim.can.protocol import CanProtocol, load_protocol

MAPPING = Path(__file__).resolve().parents[2] / 'params' / 'can' / 'sim_wheel.yaml'
J = 0.04


@pytest.fixture(scope='module')
def proto() -> CanProtocol:
    return load_protocol(MAPPING)


PERIOD_S = 0.002


class ManualClock:
    """A monotonic clock that moves only when the test says so."""

    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


class Host:
    """The host's end of the bus and a device on the same channel, on the test's clock
    (`periodic`: on its own 500 Hz thread instead)."""

    def __init__(self, proto: CanProtocol, hand: HandParams | None = None, *,
                 periodic: bool = False) -> None:
        channel = f'dev-{uuid.uuid4().hex[:8]}'
        self.proto = proto
        self.clock = ManualClock()
        self.bus = can.Bus(interface='virtual', channel=channel)
        self.device = WheelDevice(proto, WheelEmulator(ColumnParams(inertia_kgm2=J),
                                                       hand or HandParams()),
                                  DeviceParams(throttle_ratio=0.2),
                                  BusConfig(interface='virtual', channel=channel),
                                  **({} if periodic else {'clock': self.clock}))
        self.device.record()
        self.device.start(periodic=periodic)
        self.counter = 0
        self.t_s = 0.0

    def torque(self, torque_nm: float, enable: float = 1.0) -> None:
        """One torque frame, handled by the device before this returns."""
        n = self.device.counts['torque_frames']
        self.bus.send(self.proto.encode('torque', {'torque': torque_nm, 'enable': enable},
                                        counter=self.counter))
        self.counter += 1
        wait_until(lambda: self.device.counts['torque_frames'] > n, what='the torque frame')

    def run(self, periods: int, torque_nm: float | None = None, enable: float = 1.0,
            ) -> dict[str, list]:
        """`periods` device periods, each after a torque frame (None: no frame); returns
        the frames the device sent meanwhile."""
        for _ in range(periods):
            if torque_nm is not None:
                self.torque(torque_nm, enable)
            self.t_s += PERIOD_S
            self.clock.now_s = 100.0 + self.t_s
            self.device.tick()
        return self.received()

    def received(self) -> dict[str, list]:
        """Every frame the device has sent so far and this end has not read (they are on
        this bus's queue once `tick` returns)."""
        out: dict[str, list] = {'wheel': [], 'pedals': [], 'status': []}
        while (msg := self.bus.recv(0.0)) is not None:
            d = self.proto.decode(msg.arbitration_id, msg.data)
            out[d.group].append(d)
        return out

    def close(self) -> None:
        self.device.close()
        self.bus.shutdown()


@pytest.fixture
def host(proto) -> Iterator[Host]:
    h = Host(proto)
    yield h
    h.close()


def test_device_sends_state_and_pedals_every_period_and_a_10_hz_heartbeat(host):
    got = host.run(500)                               # 1 s of device time
    assert len(got['wheel']) == 500 and len(got['pedals']) == 500
    assert len(got['status']) == 10                   # the DBC's 100 ms cycle time
    assert set(np.diff([d.counter for d in got['wheel']]) % 256) == {1}
    assert got['pedals'][-1].values['throttle'] == pytest.approx(0.2)
    assert all(d.ok for frames in got.values() for d in frames)
    assert host.device.snapshot()['t_s'] == pytest.approx(1.0)


def test_device_thread_runs_near_its_rate(proto):
    """A real-time smoke test: >= 50 % of 500 Hz on a loaded 2-core machine."""
    h = Host(proto, periodic=True)
    try:
        wait_until(lambda: h.device.snapshot()['t_s'] > 0.1, 10.0, 'the device running')
        t0, k0 = time.monotonic(), h.device._loop.ticks
        wait_until(lambda: time.monotonic() - t0 >= 1.0, 5.0, 'a second')
        ticks = h.device._loop.ticks - k0
        assert 250 <= ticks <= 550
    finally:
        h.close()


def test_torque_frames_turn_the_hands_off_column_as_t_over_j(host):
    host.run(150, 0.05)                               # 0.3 s under 0.05 N m from rest
    tr = host.device.trace()
    assert tr['motor_torque_nm'].tolist() == [0.05] * 150
    t = tr['t_s']
    assert tr['angle_rad'][99] == pytest.approx(0.05 * t[99] ** 2 / (2 * J), rel=0.01)


def test_motor_lets_go_without_torque_frames_or_with_enable_clear(host):
    host.run(50, 0.05)                                # the last frame at 98 ms
    host.t_s += 0.001                                 # then periods at 103, 105, ... ms
    host.run(40)                                      # silent host: 50 ms watchdog
    tr = host.device.trace()
    assert tr['motor_torque_nm'][50:].tolist() == [0.05] * 23 + [0.0] * 17  # off at 149 ms
    assert host.device.stats()['torque_timeouts'] == 1
    host.run(50, 0.05, enable=0.0)
    assert host.device.trace()['motor_torque_nm'][-50:].tolist() == [0.0] * 50
    assert host.device.stats()['torque_frames'] == 100


def test_bad_torque_frames_are_counted_and_ignored(host, proto):
    host.bus.send(can.Message(arbitration_id=0x80, data=b'\1\2', is_extended_id=False))
    host.bus.send(proto.encode('torque', {'torque': 1.0}, counter=5))
    host.bus.send(proto.encode('torque', {'torque': 1.0}, counter=5))
    host.bus.send(proto.encode('torque', {'torque': 1.0}, counter=9))
    host.bus.send(proto.encode('wheel', {'angle': 1.0}))

    def counted() -> tuple[int, ...]:
        s = host.device.stats()
        return (s['wrong_length'], s['counter_duplicates'], s['counter_jumps'],
                s['frames_lost'], s['foreign_frames'], s['torque_frames'])
    wait_until(lambda: counted()[4] == 1, what='the last frame handled')
    assert counted() == (1, 1, 1, 3, 1, 2)


def test_scripted_hand_angle_appears_in_the_wheel_frames(proto):
    h = Host(proto, HandParams(mode='angle', profile='step', amplitude=0.4))
    try:
        last = h.run(300)['wheel'][-1]                # 0.6 s of device time
        assert last.values['angle'] == pytest.approx(0.4, abs=0.01)
    finally:
        h.close()
