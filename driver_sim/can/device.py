# SPDX-License-Identifier: Apache-2.0
"""An emulated wheel device on a python-can bus: torque frames in, state frames out.

It behaves like the rig's wheel (Odhams 2006, section 2.1.2): every period (2 ms) it
integrates the column (`emulator.WheelEmulator`) under the last demanded motor torque and
sends the wheel state and pedal frames, and a heartbeat at the DBC's cycle time. Without a
valid torque frame for ``torque_timeout_s``, or with the enable bit clear, the motor
applies no torque. Faulty torque frames are counted and ignored, like a real controller.

Every clock read goes through ``clock`` (default ``time.monotonic``), and `tick` runs one
period, so a test can drive the device on its own clock (``start(periodic=False)``).
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import can
import numpy as np

from driver_sim.can.emulator import WheelEmulator
from driver_sim.can.link import BusConfig, CanLink
from driver_sim.can.periodic import PeriodicThread
from driver_sim.can.protocol import DEVICE_GROUPS, FRAME_ERRORS, CanProtocol
from driver_sim.can.watchdog import RateMeter, RollingCounter, Watchdog
from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = ['DeviceParams', 'WheelDevice']

_TRACE_FIELDS = ('t_s', 'angle_rad', 'rate_radps', 'motor_torque_nm', 'hand_torque_nm')


@dataclass(frozen=True, slots=True)
class DeviceParams:
    """Timing and fixed inputs of the emulated device.

    Attributes
    ----------
    rate_hz : float
        Frame and integration rate [Hz] (500, section 2.1.2).
    torque_timeout_s : float
        Motor off after this long without a torque frame [s]: 50 ms, 25 periods at
        500 Hz, as the bridge's demand watchdog (`BridgeParams.torque_timeout_s`), so a
        host's late frame does not cut the motor and a dead host does after 50 ms (plus
        one period if the device's own loop was stalled then, `Watchdog.check`).
    heartbeat_period_s : float
        Status frame period [s]; 0 takes the DBC's cycle time (100 ms if none).
    throttle_ratio, brake_ratio : float
        Pedal positions sent (0-1) until `WheelDevice.set_pedals` changes them.
    """

    rate_hz: float = param(500.0, unit='Hz', doc='frame rate', range=(1.0, 10000.0))
    torque_timeout_s: float = param(0.05, unit='s', doc='motor off without torque frames for '
                                    '(50 ms: 25 periods at 500 Hz)', range=(0.001, 10.0))
    heartbeat_period_s: float = param(0.0, unit='s', doc='status frame period; 0: the DBC '
                                      'cycle time', range=(0.0, 60.0))
    throttle_ratio: float = param(0.0, unit='-', doc='throttle sent (0-1)', range=(0.0, 1.0))
    brake_ratio: float = param(0.0, unit='-', doc='brake sent (0-1)', range=(0.0, 1.0))

    def __post_init__(self) -> None:
        if not 1.0 <= self.rate_hz <= 10000.0:
            raise ConfigError(f'rate_hz must be in [1, 10000], got {self.rate_hz!r}')
        if not self.torque_timeout_s > 0.0 or self.heartbeat_period_s < 0.0:
            raise ConfigError('torque_timeout_s must be > 0 and heartbeat_period_s >= 0, got '
                              f'{self.torque_timeout_s!r}, {self.heartbeat_period_s!r}')
        for name in ('throttle_ratio', 'brake_ratio'):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f'{name} must be in [0, 1], got {getattr(self, name)!r}')


class WheelDevice:
    """The device: a CanLink, a 500 Hz loop and a WheelEmulator.

    Parameters
    ----------
    protocol : CanProtocol
        The DBC and mapping (the device sends the device groups, receives ``torque``).
    emulator : WheelEmulator
        Column and hand.
    params : DeviceParams
        Timing.
    bus : BusConfig
        Where to talk.
    bus_factory : callable, optional
        Opens the bus (default ``can.Bus``).
    on_event : callable, optional
        Called with a line of text on faults.
    clock : callable, optional
        Monotonic time [s] of every reading (default ``time.monotonic``).
    """

    def __init__(self, protocol: CanProtocol, emulator: WheelEmulator, params: DeviceParams,
                 bus: BusConfig, *, bus_factory: Callable[[BusConfig], can.BusABC] | None = None,
                 on_event: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.protocol, self.emulator, self.params = protocol, emulator, params
        self._say = on_event or (lambda _t: None)
        self._clock = clock
        self._lock = threading.Lock()
        self._period = 1.0 / params.rate_hz
        beat = ((params.heartbeat_period_s or protocol.cycle_time_s('status'))
                if protocol.has('status') else None)
        self._beat_every = max(1, round((beat or 0.1) / self._period))
        self._watchdog = Watchdog(params.torque_timeout_s, check_period_s=self._period)
        mod = protocol.counter_modulo('torque')
        self._rx_counter = RollingCounter(mod) if mod else None
        self._tx_counters = dict.fromkeys(DEVICE_GROUPS, 0)
        self._demand, self._enable = 0.0, False
        self._pedals = (params.throttle_ratio, params.brake_ratio)
        self._applied = 0.0
        self._last_tick: float | None = None
        self._n = 0
        self._trace: collections.deque[tuple[float, ...]] | None = None
        self.counts: dict[str, int] = {k: 0 for k in (
            'torque_frames', *FRAME_ERRORS, 'foreign_frames', 'counter_jumps', 'frames_lost',
            'counter_duplicates', 'torque_timeouts')}
        self._rx_rate, self._tx_rate = RateMeter(), RateMeter()
        self.link = CanLink(bus, self._on_frame, bus_factory=bus_factory, on_event=on_event)
        self._loop = PeriodicThread(self._period, self._tick, name='wheel-device',
                                    on_error=lambda e: self._say(f'device tick failed: {e}'))

    def start(self, *, periodic: bool = True) -> None:
        """Open the bus and start the loop.

        Parameters
        ----------
        periodic : bool, optional
            Start the 500 Hz thread; False leaves the periods to `tick` calls.
        """
        now = self._clock()
        self._rx_rate.rate_hz(now)
        self._tx_rate.rate_hz(now)
        self.link.start()
        if periodic:
            self._loop.start()

    def close(self) -> None:
        """Stop the loop and close the bus."""
        self._loop.stop()
        self.link.close()

    # -- inputs -------------------------------------------------------------------
    def set_hand_target(self, angle_rad: float, rate_radps: float = 0.0) -> None:
        """Where the hand steers to (hand mode ``track``)."""
        with self._lock:
            self.emulator.set_target(angle_rad, rate_radps)

    def set_pedals(self, throttle_ratio: float, brake_ratio: float) -> None:
        """Pedal positions to send from now (0-1, clipped)."""
        with self._lock:
            self._pedals = (min(max(float(throttle_ratio), 0.0), 1.0),
                            min(max(float(brake_ratio), 0.0), 1.0))

    def _on_frame(self, msg: can.Message) -> None:
        d = self.protocol.decode(msg.arbitration_id, msg.data, is_extended_id=msg.is_extended_id)
        with self._lock:
            if not d.ok:
                self.counts[d.error] += 1
                return
            if d.group != 'torque':
                self.counts['foreign_frames'] += 1
                return
            if d.counter is not None and self._rx_counter is not None:
                check = self._rx_counter.check(d.counter)
                if check.duplicate:
                    self.counts['counter_duplicates'] += 1
                    return
                if check.lost:
                    self.counts['counter_jumps'] += 1
                    self.counts['frames_lost'] += check.lost
            self.counts['torque_frames'] += 1
            self._rx_rate.tick()
            self._demand = d.values.get('torque', 0.0)
            self._enable = bool(d.values.get('enable', 1.0))
            self._watchdog.feed(self._clock())

    # -- the 500 Hz loop ----------------------------------------------------------
    def tick(self, now_s: float | None = None) -> None:
        """One period at `now_s` (default: the clock), as the device's thread runs it."""
        self._tick(self._clock() if now_s is None else now_s)

    def _tick(self, now: float) -> None:
        with self._lock:
            dt = self._period if self._last_tick is None else min(now - self._last_tick,
                                                                  10.0 * self._period)
            self._last_tick = now
            if self._watchdog.check(now):
                if self._rx_counter is not None:
                    self._rx_counter.resync()
                self._applied = 0.0
            else:
                self._applied = self._demand if self._enable else 0.0
            em = self.emulator
            em.step(dt, self._applied)
            if self._trace is not None:
                self._trace.append((em.t_s, em.angle_rad, em.rate_radps, self._applied,
                                    em.hand_torque_nm))
            frames = [('wheel', {'angle': em.angle_rad, 'rate': em.rate_radps,
                                 'motor_torque': self._applied})]
            if self.protocol.has('pedals'):
                frames.append(('pedals', {'throttle': self._pedals[0],
                                          'brake': self._pedals[1]}))
            if self.protocol.has('status') and self._n % self._beat_every == 0:
                frames.append(('status', {'status': 0.0,
                                          'enabled': float(self._applied != 0.0)}))
            self._n += 1
            out = []
            for group, values in frames:
                out.append(self.protocol.encode(group, values,
                                                counter=self._tx_counters[group]))
                self._tx_counters[group] += 1
        for msg in out:
            if self.link.send(msg):
                self._tx_rate.tick()

    # -- inspection ---------------------------------------------------------------
    def record(self, capacity: int = 100000) -> None:
        """Keep the last `capacity` ticks of (t, angle, rate, motor torque, hand torque)."""
        with self._lock:
            self._trace = collections.deque(maxlen=int(capacity))

    def trace(self) -> dict[str, np.ndarray]:
        """The recorded ticks, one array per field (empty without `record`)."""
        with self._lock:
            rows = np.array(self._trace or [], dtype=float).reshape(-1, len(_TRACE_FIELDS))
        return {name: rows[:, i] for i, name in enumerate(_TRACE_FIELDS)}

    def snapshot(self) -> dict[str, float]:
        """Device time, column state and torques now."""
        with self._lock:
            em = self.emulator
            return {'t_s': em.t_s, 'angle_rad': em.angle_rad, 'rate_radps': em.rate_radps,
                    'motor_torque_nm': self._applied, 'hand_torque_nm': em.hand_torque_nm}

    def stats(self) -> dict[str, Any]:
        """Counters of the device and its link, with rates since the previous call."""
        now = self._clock()
        with self._lock:
            out: dict[str, Any] = dict(self.counts)
            out['torque_timeouts'] = self._watchdog.timeouts
            out['late_ticks'] = self._watchdog.late_checks
            out['rx_torque_hz'] = round(self._rx_rate.rate_hz(now), 1)
            out['tx_frames_hz'] = round(self._tx_rate.rate_hz(now), 1)
        out.update(self.link.counts)
        out.update(bus_state=self.link.state, tick_overruns=self._loop.overruns,
                   tick_errors=self._loop.errors, angle_rad=round(self.emulator.angle_rad, 4))
        return out
