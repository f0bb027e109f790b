# SPDX-License-Identifier: Apache-2.0
"""CanBridge without ROS on a real virtual bus; the test plays the wheel device.

Where timing is the subject (torque periods, watchdogs, the stale republishing, the column
guard) the bridge runs on the test's clock: no torque thread, each period a `tick`, so the
results are exact whatever the machine's load."""

from __future__ import annotations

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


class ManualClock:
    """A monotonic clock that moves only when the test says so."""

    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


class Harness:
    """A bridge, what it published, and the device's end of the bus.

    With ``clock`` the bridge reads that clock and runs no torque thread: `tick` runs one
    period and returns the torque frame it sent.
    """

    def __init__(self, proto: CanProtocol, clock: ManualClock | None = None, **params) -> None:
        channel = f'bridge-{uuid.uuid4().hex[:8]}'
        self.proto = proto
        self.clock = clock
        self.device = can.Bus(interface='virtual', channel=channel)
        self.wheel: list[WheelSample] = []
        self.pedals: list[PedalSample] = []
        self.bridge = CanBridge(proto, BridgeParams(**params),
                                BusConfig(interface='virtual', channel=channel),
                                on_wheel=self.wheel.append, on_pedals=self.pedals.append,
                                **({} if clock is None else {'clock': clock}))
        self.bridge.start(periodic=clock is None)
        self.counter = 0

    def tick(self, at_s: float) -> dict:
        """Move the clock to `at_s` after its start, run one period, return its frame."""
        assert self.clock is not None
        self.clock.now_s = 100.0 + at_s
        self.bridge.tick()
        while True:
            msg = self.device.recv(5.0)
            assert msg is not None, 'the torque frame of a tick never came'
            d = self.proto.decode(msg.arbitration_id, msg.data)
            if d.group == 'torque':
                return {**d.values, 'counter': d.counter}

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


@pytest.fixture
def hc(proto) -> Iterator[Harness]:
    """A bridge on the test's clock."""
    harness = Harness(proto, ManualClock())
    yield harness
    harness.close()


def test_wheel_and_pedal_frames_come_out_as_si_samples(h):
    for i in range(10):
        h.send('wheel', {'angle': 0.01 * i, 'rate': 0.5, 'motor_torque': -0.2}, counter=i)
        h.send('pedals', {'throttle': 0.25, 'brake': 0.0}, counter=i)
    # fresh ones: the bridge publishes stale samples every 20 ms until the first frame
    wait_until(lambda: sum(not w.stale for w in h.wheel) >= 10
               and sum(not p.stale for p in h.pedals) >= 10, what='samples')
    fresh = [w for w in h.wheel if not w.stale]
    assert [round(w.angle_rad, 4) for w in fresh[-10:]] == [0.01 * i for i in range(10)]
    assert fresh[-1].rate_radps == pytest.approx(0.5, abs=1e-3)
    assert fresh[-1].motor_torque_nm == pytest.approx(-0.2, abs=1e-3)
    assert [p for p in h.pedals if not p.stale][-1].throttle_ratio == pytest.approx(0.25)


#: The demand watchdog's default: 50 ms, 25 torque periods at 500 Hz.
TIMEOUT_S = BridgeParams().torque_timeout_s
N_HELD = round(TIMEOUT_S / 0.002)


def test_each_torque_period_sends_the_demand_once_with_the_next_counter(hc):
    hc.bridge.set_torque_demand(0.3)                 # at t = 0, once
    frames = [hc.tick(0.001 + 0.002 * k) for k in range(300)]
    # the first period ramps from zero (no time yet for the slew limit), then the demand,
    # held until the 50 ms watchdog: zero with enable clear from 51 ms on
    assert N_HELD == 25
    assert [f['torque'] for f in frames[:10]] == pytest.approx([0.0] + [0.3] * 9, abs=1e-3)
    assert [f['enable'] for f in frames] == [1.0] * N_HELD + [0.0] * (300 - N_HELD)
    assert [f['torque'] for f in frames[N_HELD:]] == [0.0] * (300 - N_HELD)
    assert set(np.diff([f['counter'] for f in frames]) % 256) == {1}


def test_no_torque_demand_for_the_timeout_sends_zero_and_it_recovers(hc):
    hc.bridge.set_torque_demand(2.0)                 # at t = 0
    held = [hc.tick(0.001 + 0.002 * k) for k in range(N_HELD)]      # up to 49 ms
    assert all(f['enable'] == 1.0 for f in held) and all(f['torque'] > 0.0 for f in held[1:])
    cut = hc.tick(TIMEOUT_S + 0.0001)
    assert (cut['torque'], cut['enable']) == (0.0, 0.0)
    assert hc.bridge.diagnostics()[2]['torque_timeouts'] == 1
    hc.clock.now_s += 0.001
    hc.bridge.set_torque_demand(2.0)
    back = hc.tick(TIMEOUT_S + 0.0031)
    assert back['enable'] == 1.0 and 0.0 < back['torque'] <= 300.0 * 0.003 + 1e-3  # slewed


def test_a_late_demand_behind_a_stall_of_the_torque_thread_does_not_cut_the_motor(hc):
    """The bridge's own thread stalled 100 ms (starved, its process descheduled) while the
    demands waited in its receive queue: waking, it gives them one period before judging."""
    hc.bridge.set_torque_demand(1.0)                 # at t = 0
    assert hc.tick(0.001)['enable'] == 1.0
    woke = hc.tick(0.101)                            # 100 ms late: the checker, not the link
    catch_up = hc.tick(0.1012)                       # a periodic loop's catch-up call
    assert woke['enable'] == catch_up['enable'] == 1.0
    hc.clock.now_s = 100.0 + 0.1015
    hc.bridge.set_torque_demand(1.0)                 # the queued demand is delivered
    assert hc.tick(0.103)['enable'] == 1.0 and hc.tick(0.105)['enable'] == 1.0
    v = hc.bridge.diagnostics()[2]
    assert v['torque_timeouts'] == 0 and v['late_torque_ticks'] == 1


def test_a_dead_link_still_trips_one_period_after_the_stalled_thread_resumes(hc):
    hc.bridge.set_torque_demand(1.0)                 # at t = 0, and never again
    assert hc.tick(0.001)['enable'] == 1.0
    assert hc.tick(0.101)['enable'] == 1.0           # stalled: the verdict is held ...
    cut = hc.tick(0.103)                             # ... for one period only
    assert (cut['torque'], cut['enable']) == (0.0, 0.0)
    assert hc.bridge.diagnostics()[2]['torque_timeouts'] == 1


def test_torque_is_limited_and_slewed(proto):
    hc = Harness(proto, ManualClock(), limits=TorqueLimits(max_torque_nm=3.0,
                                                           max_slew_nmps=100.0),
                 torque_timeout_s=1.0)
    try:
        hc.bridge.set_torque_demand(50.0)
        hc.tick(0.0)                                 # the first period ramps from zero
        torques = [hc.tick(0.002 * k)['torque'] for k in range(1, 21)]
        # 100 N m/s over 2 ms periods: 0.2 N m a period, up to the 3 N m limit at 30 ms
        assert torques == pytest.approx([min(0.2 * k, 3.0) for k in range(1, 21)], abs=2e-3)
        v = hc.bridge.diagnostics()[2]
        assert v['torque_saturated'] == 21 and v['torque_slewed'] >= 15
    finally:
        hc.close()


def test_max_torque_beyond_the_dbc_range_is_refused(proto):
    with pytest.raises(ConfigError, match=r'max_torque_nm 25 exceeds the range \[-20, 20\]'):
        CanBridge(proto, BridgeParams(limits=TorqueLimits(max_torque_nm=25.0)),
                  BusConfig(interface='virtual', channel='unused'), on_wheel=print,
                  on_pedals=print)


def test_silent_wheel_is_published_stale_then_recovers(hc):
    hc.send('wheel', {'angle': 0.2})                  # at t = 0
    hc.send('pedals', {'throttle': 0.5})
    wait_until(lambda: any(not w.stale for w in hc.wheel) and hc.pedals, what='fresh')
    n = len(hc.wheel)
    for k in range(67):                 # 0.2 s of 3 ms periods, 1 ms past each deadline
        hc.tick(0.001 + 0.003 * k)
    stale = hc.wheel[n:]
    # stale at 22 ms (20 ms watchdog), then every stale_period_s = 20 ms: 43, 64, ... 190 ms
    assert len(stale) == 9 and all(w.stale for w in stale)
    assert all(w.angle_rad == pytest.approx(0.2, abs=1e-4) for w in stale)   # held
    assert any(p.stale for p in hc.pedals)
    level, message, values = hc.bridge.diagnostics()
    assert level == 2 and 'stale' in message and values['wheel_stale']
    assert values['wheel_timeouts'] == 1 and values['stale_published'] == 18   # and pedals
    hc.send('wheel', {'angle': 0.3}, counter=77)      # any counter after a silence
    wait_until(lambda: not hc.wheel[-1].stale, what='recovery')
    assert hc.bridge.diagnostics()[2]['counter_jumps'] == 0


def _guarded(hc: Harness, angles: np.ndarray, torque_nm: float) -> None:
    """Wheel frames of the column at `angles` under `torque_nm`, each handled in turn."""
    n = len(hc.wheel)
    for a in angles:
        hc.send('wheel', {'angle': float(a), 'rate': 0.0, 'motor_torque': torque_nm})
    wait_until(lambda: len(hc.wheel) >= n + len(angles), what='the wheel frames handled')


def test_column_guard_cuts_a_force_feedback_that_pumps_energy_in(hc):
    """The motor pushing the column along (1 N m over 0.3 rad = 0.3 J > 0.25 J) is no
    passive spring: zero torque with enable clear, counted, ERROR, until the demand stops."""
    hc.bridge.set_torque_demand(1.0)
    assert hc.tick(0.002)['enable'] == 1.0
    _guarded(hc, np.linspace(0.0, 0.18, 10), 1.0)    # 0.18 J: not yet
    assert hc.tick(0.004)['enable'] == 1.0 and hc.bridge.counts['guard_trips'] == 0
    hc.bridge.set_torque_demand(1.0)
    _guarded(hc, np.linspace(0.2, 0.3, 6), 1.0)      # 0.26 J at 0.26 rad: trips
    assert hc.bridge.counts['guard_trips'] == 1
    hc.bridge.set_torque_demand(1.0)                 # the vehicle goes on demanding
    cut = hc.tick(0.006)
    assert (cut['torque'], cut['enable']) == (0.0, 0.0)
    level, message, values = hc.bridge.diagnostics()
    assert level == 2 and 'column guard' in message
    assert values['guard_cut'] and values['guard_trips'] == 1
    assert values['guard_generated_j'] == pytest.approx(0.3, abs=1e-3)
    hc.bridge.set_torque_demand(1.0)
    assert hc.tick(0.02)['enable'] == 0.0            # latched while the demand flows
    assert hc.tick(0.5)['enable'] == 0.0             # and over a stall of the demand
    hc.bridge.set_torque_demand(1.0)
    assert hc.tick(0.502)['enable'] == 0.0
    assert hc.bridge.diagnostics()[2]['guard_cut']
    for k in range(1, 549):                          # the thread on time, no demand ...
        hc.tick(0.502 + 0.002 * k)
    assert hc.tick(1.6)['enable'] == 0.0             # ... for guard_rearm_s: re-armed
    hc.bridge.set_torque_demand(1.0)                 # the next trial's demand
    again = hc.tick(1.602)
    assert again['enable'] == 1.0 and again['torque'] > 0.0
    assert not hc.bridge.diagnostics()[2]['guard_cut']


def test_column_guard_lets_a_spring_return_the_column(hc):
    """A 15 N m/rad spring letting a column held at 1 rad go gives back 7.5 J: passive."""
    hc.bridge.set_torque_demand(-15.0)
    hc.tick(0.002)
    for k, chunk in enumerate(np.array_split(np.linspace(1.0, 0.0, 100), 10)):
        for a in chunk:
            _guarded(hc, np.array([a]), -15.0 * float(a))
        hc.bridge.set_torque_demand(-15.0)
        assert hc.tick(0.004 + 0.002 * k)['enable'] == 1.0
    assert hc.bridge.counts['guard_trips'] == 0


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
