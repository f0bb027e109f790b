# SPDX-License-Identifier: Apache-2.0
"""Desk mode: the display window's mouse and keyboard as steering wheel and pedals.

For a person without the CAN wheel (issue 11, point 3). The mapping is pure and clocked by
its caller:

* steering: the pointer's x in the window, ``[0, width)``, maps linearly to the wheel angle
  delta: the left edge is ``+max_steer_rad`` (delta is positive to the left, as on the
  CAN wheel), the centre 0, the right edge ``-max_steer_rad``; the rate is the backward
  difference between samples;
* pedals: while one of ``throttle_buttons`` (``brake_buttons``) is held, the throttle
  (brake) ratio rises at ``*_rise_per_s`` up to 1, and falls at ``*_fall_per_s`` to 0 once
  released, integrated exactly between events and samples;
* stale: no frame has fed the input for ``stale_after_s`` (the window froze or closed):
  the samples say so, as the CAN bridge's do when its frames stop.

Button names are the window's event names, Panda3D's: ``arrow_up``, ``w``, ``mouse1``
(left button), ``mouse3`` (right button), ... An event without its own time is taken at the
feeding frame's time; an event older than the last sample counts from that sample (the
input never rewrites what it has published).

`DeskInputPublisher` is what the display node uses: its `on_frame` hook takes each frame's
events; a thread of its own samples the input at ``rate_hz`` (>= 100 Hz, above the frame
rate) and hands each `InputSample` to a publish callback (in the graph:
``nodes.human_input``, which sends ``steer_cmd`` with source HUMAN and ``pedals``).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = ['DeskEvent', 'DeskInput', 'DeskInputPublisher', 'DeskParams', 'InputSample',
           'InputSampler']


@dataclass(frozen=True, slots=True)
class DeskParams:
    """Desk mode: mouse to wheel angle, buttons to pedals.

    Attributes
    ----------
    rate_hz : float
        Sample (publish) rate of steer_cmd and pedals [Hz], >= 100.
    max_steer_rad : float
        Wheel angle at the window's left edge (minus it at the right edge) [rad].
    invert_steer : bool
        Left edge steers right instead.
    throttle_buttons, brake_buttons : str
        Space-separated window button names that work the throttle (brake).
    throttle_rise_per_s, throttle_fall_per_s : float
        Throttle ratio change per second while held / released [1/s].
    brake_rise_per_s, brake_fall_per_s : float
        Same for the brake [1/s].
    stale_after_s : float
        No frame for this long: the samples are stale [s].
    """

    rate_hz: float = param(200.0, unit='Hz', doc='steer_cmd and pedals rate (desk mode)',
                           range=(100.0, 1000.0))
    max_steer_rad: float = param(math.pi / 2.0, unit='rad', doc='wheel angle at the '
                                 "window's left edge (minus it at the right edge)",
                                 range=(0.01, 20.0))
    invert_steer: bool = param(False, unit='', doc='the left edge steers right')
    throttle_buttons: str = param('arrow_up w mouse1', unit='', doc='window buttons working '
                                  'the throttle (space-separated)')
    brake_buttons: str = param('arrow_down s mouse3', unit='', doc='window buttons working '
                               'the brake (space-separated)')
    throttle_rise_per_s: float = param(1.0, unit='1/s', doc='throttle ratio rise while held',
                                       range=(0.01, 1000.0))
    throttle_fall_per_s: float = param(2.0, unit='1/s', doc='throttle ratio fall once '
                                       'released', range=(0.01, 1000.0))
    brake_rise_per_s: float = param(2.0, unit='1/s', doc='brake ratio rise while held',
                                    range=(0.01, 1000.0))
    brake_fall_per_s: float = param(4.0, unit='1/s', doc='brake ratio fall once released',
                                    range=(0.01, 1000.0))
    stale_after_s: float = param(0.25, unit='s', doc='no window frame for this long: stale',
                                 range=(0.01, 10.0))

    def __post_init__(self) -> None:
        if not 100.0 <= self.rate_hz <= 1000.0:
            raise ConfigError(f'desk: rate_hz must be in [100, 1000] Hz (steer_cmd at 100 Hz '
                              f'or more), got {self.rate_hz!r}')
        for name in ('max_steer_rad', 'throttle_rise_per_s', 'throttle_fall_per_s',
                     'brake_rise_per_s', 'brake_fall_per_s', 'stale_after_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f'desk: {name} must be > 0, got {value!r}')
        both = set(self.throttle_buttons.split()) & set(self.brake_buttons.split())
        if both:
            raise ConfigError(f'desk: button(s) {", ".join(sorted(both))} work both the '
                              'throttle and the brake; give each to one')
        if not self.throttle_buttons.split() or not self.brake_buttons.split():
            raise ConfigError('desk: throttle_buttons and brake_buttons need one button '
                              f'each at least, got {self.throttle_buttons!r}, '
                              f'{self.brake_buttons!r}')

    @property
    def buttons(self) -> tuple[str, ...]:
        """Every button name desk mode listens to (for the window's event bindings)."""
        return (*self.throttle_buttons.split(), *self.brake_buttons.split())


@dataclass(frozen=True, slots=True)
class DeskEvent:
    """One window event: the pointer moved, a button went down or up.

    Attributes
    ----------
    kind : str
        ``pointer``, ``press`` or ``release``.
    name : str
        The button (press, release).
    x_px : float
        Pointer x in the window [px] (pointer).
    width_px : float
        The window's width [px] (pointer).
    t_s : float or None
        When it happened [s] on the input's clock; None: the frame's time.
    """

    kind: str
    name: str = ''
    x_px: float = 0.0
    width_px: float = 0.0
    t_s: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ('pointer', 'press', 'release'):
            raise ConfigError(f'desk event kind must be pointer, press or release, got '
                              f'{self.kind!r}')

    @classmethod
    def pointer(cls, x_px: float, width_px: float, t_s: float | None = None) -> DeskEvent:
        """The pointer at `x_px` in a window `width_px` wide."""
        return cls('pointer', x_px=float(x_px), width_px=float(width_px), t_s=t_s)

    @classmethod
    def press(cls, name: str, t_s: float | None = None) -> DeskEvent:
        """Button `name` went down."""
        return cls('press', name=name, t_s=t_s)

    @classmethod
    def release(cls, name: str, t_s: float | None = None) -> DeskEvent:
        """Button `name` went up."""
        return cls('release', name=name, t_s=t_s)


@dataclass(frozen=True, slots=True)
class InputSample:
    """What a human input source publishes (as the CAN bridge's wheel and pedal samples).

    Attributes
    ----------
    t_s : float
        Sample time [s] on the source's clock.
    steer_rad, steer_rate_radps : float
        Wheel angle delta [rad] (positive left) and its rate [rad/s].
    throttle_ratio, brake_ratio : float
        0 (released) .. 1 (floored).
    stale : bool
        The source lost its input (no window frames, joystick unplugged).
    """

    t_s: float
    steer_rad: float
    steer_rate_radps: float
    throttle_ratio: float
    brake_ratio: float
    stale: bool


class DeskInput:
    """Window events -> wheel angle and pedal ratios (see the module docstring).

    Parameters
    ----------
    params : DeskParams
        The mapping.

    Notes
    -----
    `feed` (the display thread) and `sample` (the sampling thread) share the state under
    a lock. Times are the caller's (one monotonic clock for both).
    """

    def __init__(self, params: DeskParams | None = None) -> None:
        self.params = params or DeskParams()
        p = self.params
        self._throttle_names = frozenset(p.throttle_buttons.split())
        self._brake_names = frozenset(p.brake_buttons.split())
        self._lock = threading.Lock()
        self._held: set[str] = set()
        self._t: float | None = None          # time the pedal levels are integrated to
        self._throttle = self._brake = 0.0
        self._angle = 0.0
        self._last_frame: float | None = None
        self._prev: tuple[float, float] | None = None    # (t, angle) of the last sample

    def steer_angle(self, x_px: float, width_px: float) -> float:
        """The wheel angle of pointer x `x_px` in a window `width_px` wide [rad]."""
        u = min(max(x_px / width_px, 0.0), 1.0)
        angle = self.params.max_steer_rad * (1.0 - 2.0 * u)
        return -angle if self.params.invert_steer else angle

    def feed(self, events: Iterable[DeskEvent], now_s: float) -> None:
        """One frame's events, in order; `now_s`: the frame's time (events without one).

        Parameters
        ----------
        events : iterable of DeskEvent
            The frame's window events (may be empty: the frame still counts as alive).
        now_s : float
            The frame's time [s].
        """
        with self._lock:
            for e in events:
                t = now_s if e.t_s is None else e.t_s
                self._advance(t)
                if e.kind == 'pointer':
                    if e.width_px > 0.0 and math.isfinite(e.x_px):
                        self._angle = self.steer_angle(e.x_px, e.width_px)
                elif e.kind == 'press':
                    self._held.add(e.name)
                else:
                    self._held.discard(e.name)
            self._advance(now_s)
            self._last_frame = now_s if self._last_frame is None else max(self._last_frame,
                                                                          now_s)

    def _advance(self, t: float) -> None:
        """Integrate the pedal levels to `t` with the buttons held now (t in the past: no-op)."""
        if self._t is None:
            self._t = t
            return
        dt = t - self._t
        if dt <= 0.0:
            return
        p = self.params
        if self._held & self._throttle_names:
            self._throttle = min(1.0, self._throttle + p.throttle_rise_per_s * dt)
        else:
            self._throttle = max(0.0, self._throttle - p.throttle_fall_per_s * dt)
        if self._held & self._brake_names:
            self._brake = min(1.0, self._brake + p.brake_rise_per_s * dt)
        else:
            self._brake = max(0.0, self._brake - p.brake_fall_per_s * dt)
        self._t = t

    def sample(self, t_s: float) -> InputSample:
        """The input at `t_s` [s]: angle, its rate since the last sample, pedals, stale."""
        with self._lock:
            self._advance(t_s)
            angle = self._angle
            prev, rate = self._prev, 0.0
            if prev is not None and t_s > prev[0]:
                rate = (angle - prev[1]) / (t_s - prev[0])
            self._prev = (t_s, angle)
            stale = (self._last_frame is None
                     or t_s - self._last_frame > self.params.stale_after_s)
            return InputSample(t_s, angle, rate, self._throttle, self._brake, stale)


class InputSampler:
    """Call ``publish(source(now))`` every ``1 / rate_hz`` s on a thread of its own.

    Absolute deadlines (no drift); after a stall the missed samples are skipped and
    counted (``overruns``), not sent in a burst (a sample is of "now": a burst of them
    would only repeat it). An exception of `source`
    or `publish` is counted (``errors``, ``last_error``) and the loop goes on.

    Parameters
    ----------
    source : callable
        Time [s] -> InputSample.
    publish : callable
        Called with each sample.
    rate_hz : float
        Sample rate [Hz].
    clock : callable, optional
        Monotonic time [s] (default ``time.monotonic``).
    wait : callable, optional
        Waits up to its argument [s], True if asked to stop (default: the stop event's
        ``wait``; a test drives the loop on its own clock with it).
    name : str, optional
        The thread's name.
    """

    def __init__(self, source: Callable[[float], InputSample],
                 publish: Callable[[InputSample], None], rate_hz: float, *,
                 clock: Callable[[], float] = time.monotonic,
                 wait: Callable[[float], bool] | None = None,
                 name: str = 'human-input') -> None:
        if not rate_hz > 0.0:
            raise ConfigError(f'rate_hz must be > 0, got {rate_hz!r}')
        self.period_s = 1.0 / rate_hz
        self._source, self._publish, self._clock = source, publish, clock
        self._stop = threading.Event()
        self._wait = wait or self._stop.wait
        self._thread = threading.Thread(target=self.run, name=name, daemon=True)
        self.samples = self.overruns = self.errors = 0
        self.last_error = ''

    def tick(self, now_s: float) -> None:
        """One sample at `now_s` (the thread calls this; tests may call it themselves)."""
        try:
            self._publish(self._source(now_s))
            self.samples += 1
        except Exception as err:            # the loop goes on; the count shows it
            self.errors += 1
            self.last_error = repr(err)

    def start(self) -> None:
        """Start the thread."""
        self._thread.start()

    def stop(self) -> None:
        """Stop the loop and wait for its thread (idempotent; from any thread)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def run(self) -> None:
        """The loop (on the thread `start` starts), until `stop`."""
        due = self._clock()
        while not self._stop.is_set():
            now = self._clock()
            if now < due:
                self._wait(due - now)
                continue
            missed = int((now - due) / self.period_s + 1e-9)
            if missed:                      # late: samples of the past are no use
                self.overruns += missed
                due += missed * self.period_s
            self.tick(now)
            due += self.period_s


class DeskInputPublisher:
    """Desk mode for the display node: a frame hook plus a sampling thread.

    In a Panda3D display loop, e.g.::

        events = []
        for name in params.buttons:
            base.accept(name, events.append, [DeskEvent.press(name)])
            base.accept(name + '-up', events.append, [DeskEvent.release(name)])
        ...                                        # each frame:
        pointer = base.win.getPointer(0)
        if pointer.getInWindow():
            events.append(DeskEvent.pointer(pointer.getX(), base.win.getXSize()))
        desk.on_frame(events)
        events.clear()

    Parameters
    ----------
    params : DeskParams
        The mapping and the rate.
    publish : callable
        Called with each InputSample (on the sampling thread).
    clock : callable, optional
        Monotonic time [s] of the frames and the samples (default ``time.monotonic``).
    """

    def __init__(self, params: DeskParams, publish: Callable[[InputSample], None], *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.input = DeskInput(params)
        self._clock = clock
        self.sampler = InputSampler(self.input.sample, publish, params.rate_hz, clock=clock,
                                    name='desk-input')

    def on_frame(self, events: Iterable[DeskEvent]) -> None:
        """The display node's hook: call once per frame with the window's new events."""
        self.input.feed(events, self._clock())

    def start(self) -> None:
        """Start sampling."""
        self.sampler.start()

    def close(self) -> None:
        """Stop sampling (idempotent)."""
        self.sampler.stop()

    def diagnostics(self) -> dict[str, object]:
        """Counters for /diagnostics."""
        return {'input': 'desk', 'input_samples': self.sampler.samples,
                'input_overruns': self.sampler.overruns, 'input_errors': self.sampler.errors,
                'input_last_error': self.sampler.last_error}
