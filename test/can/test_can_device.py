# SPDX-License-Identifier: Apache-2.0
"""The emulated wheel device on a real virtual bus; the test plays the host."""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import can
import numpy as np
import pytest

from driver_sim.can.device import DeviceParams, WheelDevice
from driver_sim.can.emulator import ColumnParams, HandParams, WheelEmulator
from driver_sim.can.link import BusConfig
from driver_sim.can.protocol import CanProtocol, load_protocol

MAPPING = Path(__file__).resolve().parents[2] / 'params' / 'can' / 'sim_wheel.yaml'
J = 0.04


@pytest.fixture(scope='module')
def proto() -> CanProtocol:
    return load_protocol(MAPPING)


class Host:
    """The host's end of the bus and a device on the same channel."""

    def __init__(self, proto: CanProtocol, hand: HandParams | None = None) -> None:
        channel = f'dev-{uuid.uuid4().hex[:8]}'
        self.proto = proto
        self.bus = can.Bus(interface='virtual', channel=channel)
        self.device = WheelDevice(proto, WheelEmulator(ColumnParams(inertia_kgm2=J),
                                                       hand or HandParams()),
                                  DeviceParams(throttle_ratio=0.2),
                                  BusConfig(interface='virtual', channel=channel))
        self.device.record()
        self.device.start()
        self._stop = threading.Event()
        self._sender: threading.Thread | None = None
        self.counter = 0

    def drive(self, torque_nm: float, enable: float = 1.0) -> None:
        """Send torque frames at 500 Hz from a thread until stop()."""
        self.stop()
        self._stop.clear()

        def run() -> None:
            due = time.monotonic()
            while not self._stop.is_set():
                self.bus.send(self.proto.encode('torque', {'torque': torque_nm,
                                                           'enable': enable},
                                                counter=self.counter))
                self.counter += 1
                due += 0.002
                time.sleep(max(due - time.monotonic(), 0.0))
        self._sender = threading.Thread(target=run, daemon=True)
        self._sender.start()

    def stop(self) -> None:
        self._stop.set()
        if self._sender is not None:
            self._sender.join()

    def received(self, duration_s: float) -> dict[str, list]:
        out: dict[str, list] = {'wheel': [], 'pedals': [], 'status': []}
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            msg = self.bus.recv(0.01)
            if msg is not None:
                d = self.proto.decode(msg.arbitration_id, msg.data)
                out[d.group].append(d)
        return out

    def close(self) -> None:
        self.stop()
        self.device.close()
        self.bus.shutdown()


@pytest.fixture
def host(proto) -> Iterator[Host]:
    h = Host(proto)
    yield h
    h.close()


def test_device_sends_state_and_pedals_at_500_hz_and_a_10_hz_heartbeat(host):
    host.received(0.1)
    got = host.received(1.0)
    assert 450 <= len(got['wheel']) <= 550 and 450 <= len(got['pedals']) <= 550
    assert 8 <= len(got['status']) <= 12
    assert set(np.diff([d.counter for d in got['wheel']]) % 256) == {1}
    assert got['pedals'][-1].values['throttle'] == pytest.approx(0.2)
    assert all(d.ok for frames in got.values() for d in frames)


def test_torque_frames_turn_the_hands_off_column_as_t_over_j(host):
    host.drive(0.05)
    time.sleep(0.3)
    host.stop()
    tr = host.device.trace()
    on = np.flatnonzero(tr['motor_torque_nm'] != 0.0)
    t = tr['t_s'][on] - tr['t_s'][on[0] - 1]            # the first tick under torque
    i = np.searchsorted(t, 0.2)
    expected = 0.05 * t[i] ** 2 / (2 * J)
    assert tr['angle_rad'][on[i]] == pytest.approx(expected, rel=0.05)


def test_motor_lets_go_without_torque_frames_or_with_enable_clear(host):
    host.drive(0.05)
    time.sleep(0.1)
    host.stop()
    time.sleep(0.1)
    tr = host.device.trace()
    assert tr['motor_torque_nm'][-10:].tolist() == [0.0] * 10
    assert host.device.stats()['torque_timeouts'] == 1
    host.drive(0.05, enable=0.0)
    time.sleep(0.1)
    assert host.device.snapshot()['motor_torque_nm'] == 0.0
    assert host.device.stats()['torque_frames'] > 50


def test_bad_torque_frames_are_counted_and_ignored(host, proto):
    host.bus.send(can.Message(arbitration_id=0x80, data=b'\1\2', is_extended_id=False))
    host.bus.send(proto.encode('torque', {'torque': 1.0}, counter=5))
    host.bus.send(proto.encode('torque', {'torque': 1.0}, counter=5))
    host.bus.send(proto.encode('torque', {'torque': 1.0}, counter=9))
    host.bus.send(proto.encode('wheel', {'angle': 1.0}))
    time.sleep(0.1)
    s = host.device.stats()
    assert (s['wrong_length'], s['counter_duplicates'], s['counter_jumps'], s['frames_lost'],
            s['foreign_frames'], s['torque_frames']) == (1, 1, 1, 3, 1, 2)


def test_scripted_hand_angle_appears_in_the_wheel_frames(proto):
    h = Host(proto, HandParams(mode='angle', profile='step', amplitude=0.4))
    try:
        # 0.6 s of the device's own time (on a loaded machine it runs behind the wall
        # clock), then the newest frame: drain what queued meanwhile.
        deadline = time.monotonic() + 10.0
        while h.device.snapshot()['t_s'] < 0.6:
            assert time.monotonic() < deadline, 'the device did not run 0.6 s in 10 s'
            time.sleep(0.01)
        while h.bus.recv(0.0) is not None:
            pass
        last = h.received(0.05)['wheel'][-1]
        assert last.values['angle'] == pytest.approx(0.4, abs=0.01)
    finally:
        h.close()
