# SPDX-License-Identifier: Apache-2.0
"""The host side of the wheel protocol: frames in -> wheel and pedal samples, torque out.

Threads: the link's receive thread decodes each frame and hands good ones to `on_wheel` /
`on_pedals` at once (the rate frames arrive, lowest latency); a `PeriodicThread` sends the
torque frame every ``1 / torque_rate_hz`` and watches the inputs. Rules:

- a frame is refused and counted when its id is unknown, its length is not the DBC's,
  cantools cannot decode it or a mapped value is outside its DBC range; a repeated
  counter (duplicate) is dropped, a counter jump is counted with the frames it lost;
- no torque demand for ``torque_timeout_s`` -> zero torque with the enable bit clear;
  the next demand ramps up through the slew limit;
- no valid wheel (pedal) frame for ``wheel_timeout_s`` -> the last values are republished
  with ``stale=True`` every ``stale_period_s`` until frames come back (the counter is
  resynchronised, so a device restart is not a jump);
- no heartbeat for ``heartbeat_timeout_s``, or a status other than 0, is a warning;
- the column guard (`ColumnGuard`, a passivity observer fed by every wheel frame) trips when
  the force feedback has generated more than ``guard_energy_j`` — the vehicle's delayed
  spring/damper loop going unstable: zero torque with the enable bit clear, counted
  (``guard_trips``) and an ERROR on /diagnostics, latched until no torque demand has come
  for ``guard_rearm_s`` (the trial is over); the next demand stream starts armed.

Every clock read goes through ``clock`` (default ``time.monotonic``), and `tick` runs one
torque period, so a test can drive the bridge on its own clock (``start(periodic=False)``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import can

from driver_sim.can.column_guard import ColumnGuard
from driver_sim.can.link import BusConfig, CanLink
from driver_sim.can.periodic import PeriodicThread
from driver_sim.can.protocol import DEVICE_GROUPS, FRAME_ERRORS, CanProtocol
from driver_sim.can.torque_limiter import TorqueLimiter, TorqueLimits
from driver_sim.can.watchdog import RateMeter, RollingCounter, Watchdog
from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = ['BRIDGE_COUNTERS', 'BridgeParams', 'CanBridge', 'PedalSample', 'WheelSample']

#: Counters of the bridge itself (CanLink adds LINK_COUNTERS).
BRIDGE_COUNTERS = (*FRAME_ERRORS, 'remote_frames', 'foreign_frames', 'counter_jumps',
                   'frames_lost', 'counter_duplicates', 'stale_published', 'guard_trips')
_LEVEL_OK, _LEVEL_WARN, _LEVEL_ERROR = 0, 1, 2
_FAULTS = (*FRAME_ERRORS, 'remote_frames', 'foreign_frames', 'counter_jumps',
           'counter_duplicates', 'bus_errors', 'error_frames', 'handler_errors',
           'send_failures', 'send_skipped', 'open_failures', 'guard_trips')


@dataclass(frozen=True, slots=True)
class BridgeParams:
    """Timing and limits of the bridge.

    Attributes
    ----------
    torque_rate_hz : float
        Torque frame rate [Hz] (500, section 2.1.2).
    limits : TorqueLimits
        Magnitude and slew limits of the torque sent.
    torque_timeout_s : float
        No demand for this long -> zero torque [s]. 50 ms: 25 missed periods at 500 Hz, so
        a late demand (the vehicle's host stalled: up to ~30 ms measured with real-time
        scheduling on a shared 2-core machine whose kernel does not preempt, issue 10) does
        not cut the motor, and no longer than the column loop's own stability margin
        lambda_col / K_col = 50 ms, beyond which a demand is of no use. A dead link trips
        after 50 ms, plus one torque period if this bridge's own thread was stalled at that
        moment (`Watchdog.check`). 20 ms (10 periods) cut the motor 8 times in 10 minutes.
    wheel_timeout_s : float
        No wheel / pedal frame for this long -> stale [s].
    heartbeat_timeout_s : float
        No status frame for this long -> warning [s].
    stale_period_s : float
        Republish period of stale inputs [s].
    guard_energy_j : float
        The column guard trips when the force feedback has generated this much energy
        beyond what a passive spring could give back [J], > 0 (inf: no guard). 0.25 J is
        the kinetic energy of the thesis rig's column (J = 0.04 kg m^2,
        VehicleParams.column_inertia_kgm2) turning at 3.5 rad/s (200 deg/s), a brisk
        steering movement; a whole 0.5 N m step response of the column holds 0.03 J.
    guard_rearm_s : float
        A guard trip holds until no demand came for this long [s], > 0. 1 s: far longer
        than any gap of a running trial's demand (one every 2 ms; a stall of the host long
        enough to trip ``torque_timeout_s`` is not the end of the trial), far shorter than
        the pause between two trials.
    """

    torque_rate_hz: float = param(500.0, unit='Hz', doc='torque frame rate',
                                  range=(1.0, 10000.0))
    limits: TorqueLimits = field(default_factory=TorqueLimits)
    torque_timeout_s: float = param(0.05, unit='s', doc='no torque_demand for this long: '
                                    'zero torque (50 ms: 25 periods at 500 Hz)',
                                    range=(0.001, 10.0))
    wheel_timeout_s: float = param(0.02, unit='s', doc='no wheel/pedal frame for this long: '
                                   'stale', range=(0.001, 10.0))
    heartbeat_timeout_s: float = param(0.5, unit='s', doc='no heartbeat for this long: '
                                       'warning', range=(0.001, 60.0))
    stale_period_s: float = param(0.02, unit='s', doc='republish period of stale inputs',
                                  range=(0.001, 10.0))
    guard_energy_j: float = param(0.25, unit='J', doc='column guard: cut the torque when the '
                                  'force feedback has generated this much energy',
                                  range=(0.001, 1e6))
    guard_rearm_s: float = param(1.0, unit='s', doc='a guard trip holds until no '
                                 'torque_demand for this long', range=(0.001, 3600.0))

    def __post_init__(self) -> None:
        if not 1.0 <= self.torque_rate_hz <= 10000.0:
            raise ConfigError(f'torque_rate_hz must be in [1, 10000], got '
                              f'{self.torque_rate_hz!r}')
        for name in ('torque_timeout_s', 'wheel_timeout_s', 'heartbeat_timeout_s',
                     'stale_period_s', 'guard_rearm_s'):
            if not getattr(self, name) > 0.0:
                raise ConfigError(f'{name} must be > 0, got {getattr(self, name)!r}')
        if not self.guard_energy_j > 0.0:
            raise ConfigError(f'guard_energy_j must be > 0 (inf: no column guard), got '
                              f'{self.guard_energy_j!r}')


@dataclass(frozen=True, slots=True)
class WheelSample:
    """The wheel as the bridge publishes it.

    Attributes
    ----------
    angle_rad, rate_radps : float
        delta [rad] (positive left) and its rate [rad/s].
    motor_torque_nm : float
        Torque the device reports applying.
    counter, status : int
        Rolling counter of the frame; device status (0 OK) of the last heartbeat.
    stale : bool
        No valid wheel frame within the timeout: the values are the last good ones.
    """

    angle_rad: float
    rate_radps: float
    motor_torque_nm: float
    counter: int
    status: int
    stale: bool


@dataclass(frozen=True, slots=True)
class PedalSample:
    """Pedal positions.

    Attributes
    ----------
    throttle_ratio, brake_ratio : float
        0 (released) .. 1 (floored).
    stale : bool
        No valid pedal frame within the timeout.
    """

    throttle_ratio: float
    brake_ratio: float
    stale: bool


class CanBridge:
    """The bridge's logic and threads, with no ROS (see the module docstring).

    Parameters
    ----------
    protocol : CanProtocol
        DBC and mapping.
    params : BridgeParams
        Timing and limits; ``limits.max_torque_nm`` must lie in the torque signal's range.
    bus : BusConfig
        The bus.
    on_wheel : callable
        Called with a WheelSample per good wheel frame (receive thread) and per stale
        period (torque thread).
    on_pedals : callable
        Same for PedalSample.
    bus_factory : callable, optional
        Opens the bus (default ``can.Bus``).
    on_event : callable, optional
        Called with a line of text per fault or recovery.
    clock : callable, optional
        Monotonic time [s] of every reading (default ``time.monotonic``).

    Raises
    ------
    ConfigError
        If the torque limit exceeds what the torque signal can carry.
    """

    def __init__(self, protocol: CanProtocol, params: BridgeParams, bus: BusConfig, *,
                 on_wheel: Callable[[WheelSample], None],
                 on_pedals: Callable[[PedalSample], None],
                 bus_factory: Callable[[BusConfig], can.BusABC] | None = None,
                 on_event: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        lo, hi = protocol.role_range('torque', 'torque')
        if not (lo <= -params.limits.max_torque_nm and params.limits.max_torque_nm <= hi):
            raise ConfigError(f'max_torque_nm {params.limits.max_torque_nm:g} exceeds the '
                              f'range [{lo:g}, {hi:g}] N m of {protocol.message_name("torque")}'
                              f' in {protocol.source}; lower max_torque_nm')
        self.protocol, self.params = protocol, params
        self._on_wheel, self._on_pedals = on_wheel, on_pedals
        self._say = on_event or (lambda _t: None)
        self._clock = clock
        self._lock = threading.Lock()
        groups = [g for g in DEVICE_GROUPS if protocol.has(g)]
        timeouts = {'wheel': params.wheel_timeout_s, 'pedals': params.wheel_timeout_s,
                    'status': params.heartbeat_timeout_s}
        period = 1.0 / params.torque_rate_hz       # the torque thread checks them all
        self._watch = {g: Watchdog(timeouts[g], check_period_s=period) for g in groups}
        self._counters = {g: RollingCounter(m) for g in groups
                          if (m := protocol.counter_modulo(g))}
        self._rates = {g: RateMeter() for g in (*groups, 'torque')}
        self._demand = Watchdog(params.torque_timeout_s, check_period_s=period)
        self._demand_nm = 0.0
        self._limiter = TorqueLimiter(params.limits)
        self._guard = ColumnGuard(params.guard_energy_j, params.limits.max_torque_nm)
        self._tx_counter = 0
        self._last_tick: float | None = None
        self._wheel = WheelSample(0.0, 0.0, 0.0, 0, 0, True)
        self._pedals = PedalSample(0.0, 0.0, True)
        self._prev_angle: tuple[float, float] | None = None
        self._status, self._enabled = 0, 0
        self._stale_due = {g: 0.0 for g in ('wheel', 'pedals') if g in groups}
        self.counts = dict.fromkeys(BRIDGE_COUNTERS, 0)
        self._reported = dict.fromkeys(_FAULTS, 0)
        self.link = CanLink(bus, self._on_frame, bus_factory=bus_factory, on_event=on_event)
        self._loop = PeriodicThread(1.0 / params.torque_rate_hz, self._tick, name='can-torque',
                                    on_error=lambda e: self._say(f'torque tick failed: {e}'))

    # -- life cycle ---------------------------------------------------------------
    def start(self, *, periodic: bool = True) -> None:
        """Open the bus (or leave it to the reopen loop) and start both threads.

        Parameters
        ----------
        periodic : bool, optional
            Start the torque thread; False leaves the torque periods to `tick` calls.
        """
        now = self._clock()
        for meter in self._rates.values():
            meter.rate_hz(now)          # rates on /diagnostics count from here
        self.link.start()
        if periodic:
            self._loop.start()

    def close(self) -> None:
        """Stop sending, tell the motor to let go, close the bus."""
        self._loop.stop()
        self.link.send(self.protocol.encode('torque', {'torque': 0.0, 'enable': 0.0},
                                            counter=self._tx_counter))
        self.link.close()

    def set_torque_demand(self, torque_nm: float) -> None:
        """The torque the vehicle wants on the column [N m] (any thread)."""
        with self._lock:
            self._demand_nm = float(torque_nm)
            self._demand.feed(self._clock())

    # -- receive thread -----------------------------------------------------------
    def _refuse(self, what: str, detail: str) -> None:
        self.counts[what] += 1
        self._say(f'refused frame ({what}): {detail}')

    def _on_frame(self, msg: can.Message) -> None:
        now = self._clock()
        if msg.is_remote_frame:
            with self._lock:
                self._refuse('remote_frames', f'id 0x{msg.arbitration_id:x}')
            return
        d = self.protocol.decode(msg.arbitration_id, msg.data, is_extended_id=msg.is_extended_id)
        wheel = pedals = None
        with self._lock:
            if not d.ok:
                self._refuse(d.error, d.detail)
                return
            if d.group not in self._watch:
                self._refuse('foreign_frames', f'{d.group} frame from another sender')
                return
            counter = self._counters.get(d.group)
            if counter is not None and d.counter is not None:
                check = counter.check(d.counter)
                if check.duplicate:
                    self._refuse('counter_duplicates', f'{d.group} counter {d.counter}')
                    return
                if check.lost:
                    self.counts['counter_jumps'] += 1
                    self.counts['frames_lost'] += check.lost
            if self._watch[d.group].feed(now):
                self._say(f'{d.group} frames are back')
            self._rates[d.group].tick()
            v = d.values
            if d.group == 'wheel':
                wheel = self._wheel = WheelSample(
                    v['angle'], self._rate(v, msg.timestamp or now), v.get('motor_torque', 0.0),
                    d.counter or 0, self._status, False)
                # the torque applied over the frame interval: as the device reports it, else
                # as sent (a frame or two earlier)
                applied = v.get('motor_torque', self._limiter.output_nm)
                if self._guard.on_wheel(v['angle'], applied):
                    self.counts['guard_trips'] += 1
                    self._say(f'column guard: the force feedback generated '
                              f'{self._guard.generated_j:.2f} J (> {self._guard.energy_j:g} J; '
                              'its loop is delayed beyond stability): motor torque cut')
            elif d.group == 'pedals':
                pedals = self._pedals = PedalSample(v.get('throttle', 0.0),
                                                    v.get('brake', 0.0), False)
            else:
                self._status = int(v.get('status', 0))
                self._enabled = int(v.get('enabled', 0))
        if wheel is not None:
            self._on_wheel(wheel)
        if pedals is not None:
            self._on_pedals(pedals)

    def _rate(self, values: dict[str, float], t_s: float) -> float:
        """The mapped rate, else the backward difference of the angle."""
        angle = values['angle']
        prev, self._prev_angle = self._prev_angle, (t_s, angle)
        if 'rate' in values:
            return values['rate']
        if prev is None or t_s <= prev[0]:
            return self._wheel.rate_radps
        return (angle - prev[1]) / (t_s - prev[0])

    # -- torque thread ------------------------------------------------------------
    def tick(self, now_s: float | None = None) -> None:
        """One torque period at `now_s` (default: the clock), as the torque thread runs it."""
        self._tick(self._clock() if now_s is None else now_s)

    def _tick(self, now: float) -> None:
        stale_out: list[Any] = []
        with self._lock:
            dt = 0.0 if self._last_tick is None else now - self._last_tick
            self._last_tick = now
            was_active = not self._demand.is_expired
            if self._demand.check(now):
                torque, enable = self._limiter.release(), 0.0
                if was_active:
                    self._say('no torque demand: motor torque set to zero')
                if self._demand.age_s(now) > self.params.guard_rearm_s:
                    self._guard.arm()           # the stream is over; the next starts armed
            elif self._guard.tripped:
                torque, enable = self._limiter.release(), 0.0
            else:
                torque, enable = self._limiter.step(self._demand_nm, dt), 1.0
            msg = self.protocol.encode('torque', {'torque': torque, 'enable': enable},
                                       counter=self._tx_counter)
            self._tx_counter += 1
            for group, due in self._stale_due.items():
                watch = self._watch[group]
                fresh = not watch.is_expired
                if not watch.check(now):
                    continue
                if fresh:
                    self._say(f'no {group} frames for {watch.timeout_s * 1e3:g} ms: stale')
                    if group in self._counters:
                        self._counters[group].resync()
                    if group == 'wheel':
                        self._prev_angle = None
                if now >= due:
                    self._stale_due[group] = now + self.params.stale_period_s
                    self.counts['stale_published'] += 1
                    if group == 'wheel':
                        w = self._wheel
                        stale_out.append(WheelSample(w.angle_rad, 0.0, w.motor_torque_nm,
                                                     w.counter, self._status, True))
                    else:
                        p = self._pedals
                        stale_out.append(PedalSample(p.throttle_ratio, p.brake_ratio, True))
        if self.link.send(msg):
            self._rates['torque'].tick()
        for sample in stale_out:
            (self._on_wheel if isinstance(sample, WheelSample) else self._on_pedals)(sample)

    # -- diagnostics --------------------------------------------------------------
    def diagnostics(self) -> tuple[int, str, dict[str, Any]]:
        """Level (0 OK, 1 WARN, 2 ERROR), a one-line summary and every counter and rate.

        Rates are over the time since the previous call; the level is WARN when any fault
        counter grew since then, so a fault shows for one diagnostics period at least.
        """
        now = self._clock()
        link = self.link
        with self._lock:
            values: dict[str, Any] = dict(self.counts)
            values.update(link.counts)
            for g, meter in self._rates.items():
                values[f'{g}_hz'] = round(meter.rate_hz(now), 1)
                values[f'{g}_frames'] = meter.count
            # the torque thread's verdicts: a diagnostics call must not trip a watchdog
            # in the grace the thread gives frames after a stall of its own
            stale = {g: w.is_expired for g, w in self._watch.items()}
            for g, w in self._watch.items():
                values[f'{g}_timeouts'] = w.timeouts
                values[f'{g}_stale'] = stale[g]
            values.update(torque_timeouts=self._demand.timeouts,
                          torque_demand_active=not self._demand.is_expired,
                          late_torque_ticks=self._demand.late_checks,
                          torque_sent_nm=round(self._limiter.output_nm, 4),
                          torque_saturated=self._limiter.saturated,
                          torque_slewed=self._limiter.slewed,
                          guard_cut=self._guard.tripped,
                          guard_generated_j=round(self._guard.peak_generated_j, 4),
                          device_status=self._status, motor_enabled=self._enabled)
        values.update(bus_state=link.state, interface=link.config.interface,
                      channel=link.config.channel, tick_overruns=self._loop.overruns,
                      tick_errors=self._loop.errors, last_error=link.last_error)
        grew = [k for k in _FAULTS if values.get(k, 0) > self._reported[k]]
        self._reported = {k: values.get(k, 0) for k in _FAULTS}
        values['receiving'] = link.receiving
        if not link.receiving:
            return _LEVEL_ERROR, 'CAN receive thread is not running', values
        if not link.is_open:
            return _LEVEL_ERROR, f'CAN bus down: {link.last_error}', values
        if stale.get('wheel', False):
            return _LEVEL_ERROR, 'no wheel frames: steering input stale', values
        if values['guard_cut']:
            return _LEVEL_ERROR, (f'column guard cut the torque: the force feedback generated '
                                  f'{values["guard_generated_j"]:g} J (its loop is delayed '
                                  'beyond stability)'), values
        problems = [f'{k} +' for k in grew]
        if stale.get('pedals'):
            problems.append('pedals stale')
        if stale.get('status'):
            problems.append('no heartbeat')
        if self._status:
            problems.append(f'device status {self._status}')
        if problems:
            return _LEVEL_WARN, ', '.join(problems), values
        return _LEVEL_OK, (f'wheel {values.get("wheel_hz", 0.0):g} Hz, torque '
                           f'{values["torque_hz"]:g} Hz, bus {values["bus_state"]}'), values
