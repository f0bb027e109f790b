# SPDX-License-Identifier: Apache-2.0
"""When the vehicle steps, without ROS: real time on the wall clock, or lock-step.

vehicle_dynamics feeds every input and clock event to a `VehicleScheduler` and publishes the
`Output`s it returns. The scheduler owns the trial's `VehicleLoop` and decides:

* **which steering source** is accepted (one at a time; others are refused and counted);
* **real time** (a human drives; the vehicle never waits): the steps due by the wall clock
  are run at each timer callback, catching up after a hiccup (an overrun); with
  ``tick_on_input`` the human's wheel frames clock the loop (each fresh frame runs one step
  at once, at most two steps ahead of the wall clock) and, while frames flow, the timer
  keeps one step behind as the fallback for late frames; inputs older than their timeout
  are stale;
  with ``await_wheel`` a human-steered trial starts only once the wheel's input is fresh,
  so no trial begins on a wheel whose nodes are still starting (or dead);
* **lock-step** (accelerated): at each driver instant the vehicle waits for the inputs of
  that instant (the virtual driver's steer, and its pedals in free-speed trials) and for
  the monitor's and recorder's acknowledgements, then runs as fast as it can. A trial
  starts only once the vehicle's own lock-step streams are matched (`streams_matched`,
  set by the node) besides every ready node's ``ready``; `blocked_on` names what a
  stalled lock-step waits for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from driver_sim.core.road import Road
from driver_sim.errors import ConfigError
from driver_sim.io.node_schema import VEHICLE_DYNAMICS
from driver_sim.sim.lockstep import LockStepGate
from driver_sim.sim.vehicle_loop import Tick, TrialSetup, VehicleLoop
from driver_sim.topics import HUMAN_SOURCES, TOPICS, topic

__all__ = ['FRAME_LEAD', 'STEER_SOURCES', 'Output', 'SchedulerParams', 'VehicleScheduler']

#: Steering sources, as the SteerCommand message names them.
STEER_SOURCES = ('human', 'virtual')

#: At most this many steps per real-time callback (a long stall is not replayed at once).
_MAX_CATCH_UP = 50
#: ``tick_on_input``: a wheel frame may step the vehicle up to this many step boundaries
#: past the wall clock (the step it falls in and the next), so a frame that shares a step
#: with the previous one (the wheel's and the vehicle's 500 Hz drift in phase; jitter)
#: still gets a step of its own, and a burst of queued frames cannot run ahead.
FRAME_LEAD = 2
#: A standalone lock-step trial (``auto_start``, no runner) starts at this simulated time
#: [s] (not 0: a zero header stamp means "unstamped" to the recorder).
_AUTO_START_SIM_S = 1.0


@dataclass(frozen=True, slots=True)
class Output:
    """One integration step to publish.

    Attributes
    ----------
    tick : Tick
        The step.
    trial_index : int
        Its trial.
    stale : bool
        Real time: the active source's input was older than its timeout.
    state : bool
        Publish ``vehicle_state`` (every ``state_every`` ticks, driver instants, the end),
        and ``torque_demand`` with it.
    sampled : bool
        A driver instant (or the end): ``vehicle_state_sampled`` (and ``/clock`` in
        lock-step).
    pose : bool
        Publish ``vehicle_pose`` (only with a state).
    """

    tick: Tick
    trial_index: int
    stale: bool
    state: bool
    sampled: bool
    pose: bool


#: The vehicle node's parameters (io.node_schema): the defaults below are theirs.
_NODE = VEHICLE_DYNAMICS


@dataclass(frozen=True, slots=True)
class SchedulerParams:
    """How the vehicle node schedules its steps (its ROS parameters).

    Attributes
    ----------
    lockstep : bool
        Accelerated lock-step (else real time).
    source : str
        Initially active steering source, one of `STEER_SOURCES`.
    timeouts_s : dict
        source -> input age after which it is stale [s] (real time).
    state_every : int
        Publish every N-th state (driver instants always).
    pose_every : int
        Publish every N-th pose.
    tick_on_input : bool
        Real time, human wheel: a frame runs the step it falls in at once.
    await_pedals : bool
        Lock-step free-speed trials: also wait for the pedals of each instant.
    await_wheel : bool
        Real time, human source: start a trial only when the wheel's steer input is fresh
        (younger than its timeout), so tick 0 already has the wheel.
    auto_start : bool
        Start a trial when a road arrives with no trial event (standalone use).
    fixed_speed_mps : float
        The auto-started trial's speed (0: pedals).
    """

    lockstep: bool = False
    source: str = _NODE['steer_source'].default
    timeouts_s: dict[str, float] = field(default_factory=lambda: {
        'human': _NODE['steer_timeout_s'].default,
        'virtual': _NODE['virtual_steer_timeout_s'].default})
    state_every: int = _NODE['state_every_ticks'].default
    pose_every: int = 10
    tick_on_input: bool = _NODE['tick_on_input'].default
    await_pedals: bool = _NODE['await_pedals'].default
    await_wheel: bool = _NODE['await_wheel'].default
    auto_start: bool = _NODE['auto_start'].default
    fixed_speed_mps: float = _NODE['fixed_speed_mps'].default

    def __post_init__(self) -> None:
        if self.source not in STEER_SOURCES:
            raise ConfigError(f'steer_source must be one of {list(STEER_SOURCES)}, got '
                              f'{self.source!r}')


class VehicleScheduler:
    """Decide when `loop` steps; every ``on_*`` returns the steps to publish, in order.

    Parameters
    ----------
    loop : VehicleLoop
        The trial integrator.
    gate : LockStepGate
        Who must be ready / acknowledge.
    params : SchedulerParams
        Scheduling options.
    """

    def __init__(self, loop: VehicleLoop, gate: LockStepGate, params: SchedulerParams) -> None:
        if loop.steps_per_sample % params.state_every:
            raise ConfigError(f'state_every_ticks ({params.state_every}) must divide the '
                              f'{loop.steps_per_sample} steps of a driver period')
        self.loop, self.gate, self.params = loop, gate, params
        self.source = params.source
        self._auto = params.auto_start
        self._roads: dict[int, Road] = {}
        self._pending: TrialSetup | None = None
        self._rt_start: TrialSetup | None = None    # real time: start at the next tick
        self._awaiting: set[str] = set()             # lock-step: inputs not yet in
        self._last_input_s: float | None = None
        self._last_steer = (0.0, 0.0)               # the active source's, for a gated start
        self._held_by_wheel = False                  # the last start try waited for it
        #: The vehicle's own lock-step publishers are matched (the node sets it; a trial
        #: does not start before).
        self.streams_matched = True
        self.stats = {'ticks': 0, 'overruns': 0, 'stale_ticks': 0, 'refused_steer': 0,
                      'stale_pedals': 0, 'trials': 0}

    # -- inputs -----------------------------------------------------------------------
    def on_steer(self, source: str, angle_rad: float, rate_radps: float, *, stamp_s: float,
                 stale: bool, now_s: float) -> list[Output] | None:
        """A steer command; None if refused (not the active source)."""
        if source != self.source:
            self.stats['refused_steer'] += 1
            return None
        if stale:       # the source lost its own input: keep holding the last angle
            return []
        self.loop.set_steer(angle_rad, rate_radps)
        self._last_steer = (angle_rad, rate_radps)
        self._last_input_s = now_s
        if self._pending is not None:          # the trial may have waited for the wheel
            return self._try_start(now_s)
        out: list[Output] = []
        if (self.params.tick_on_input and not self.params.lockstep and source == 'human'
                and self._rt_start is None):
            out += self._catch_up(now_s, early=True)
        return out + self._arrived('steer', stamp_s, now_s)

    def on_pedals(self, throttle_ratio: float, brake_ratio: float, *, stamp_s: float,
                  stale: bool, now_s: float) -> list[Output]:
        """Pedal positions (stale ones are held and counted)."""
        if stale:
            self.stats['stale_pedals'] += 1
            return []
        self.loop.set_pedals(throttle_ratio, brake_ratio)
        return self._arrived('pedals', stamp_s, now_s)

    def _arrived(self, what: str, stamp_s: float, now_s: float) -> list[Output]:
        """Lock-step: an input of the awaited instant is in; go on when all are."""
        if what not in self._awaiting or self.loop.trial is None:
            return []
        expected = self.loop.trial.t0_s + self.loop.tick_index * self.loop.step_s
        if abs(stamp_s - expected) >= 1e-6:
            return []
        self._awaiting.discard(what)
        return [] if self._awaiting else self._advance(now_s)

    def on_road(self, trial_index: int, road: Road, *, now_s: float) -> list[Output]:
        """The road of a trial (latched)."""
        self._roads = {trial_index: road}
        if self._auto and self._pending is None and self.loop.trial is None:
            # standalone (no runner): real time starts now; lock-step owns /clock and starts
            # it at _AUTO_START_SIM_S (the wall clock would stamp the bag in wall time)
            t0 = _AUTO_START_SIM_S if self.params.lockstep else now_s
            self._pending = TrialSetup(trial_index, t0, self.params.fixed_speed_mps, 20.0,
                                       0.0)
            self.gate.reset(trial_index)
        return self._try_start(now_s)

    def on_trial(self, event: str, setup: TrialSetup, *, now_s: float) -> list[Output]:
        """A trial event: ``start`` (with its setup; real time re-stamps t0) or ``end``."""
        self._auto = False
        if event == 'end':
            self.loop.stop()
            self._pending = None
            return []
        if not self.params.lockstep:
            setup = TrialSetup(setup.index, now_s, setup.speed_mps, setup.initial_speed_mps,
                               setup.duration_s)
        self._pending = setup
        self.gate.reset(setup.index)
        return self._try_start(now_s)

    def on_ack(self, node: str, trial_index: int, tick: int, status: str, *,
               now_s: float) -> list[Output]:
        """A StepAck."""
        self.gate.on_ack(node, trial_index, tick, status)
        if self._pending is not None:
            return self._try_start(now_s)
        if self.params.lockstep and not self._awaiting:
            return self._advance(now_s)
        return []

    def on_streams_matched(self, *, now_s: float) -> list[Output]:
        """The vehicle's lock-step streams are matched: a pending trial may start."""
        self.streams_matched = True
        return self._try_start(now_s) if self._pending is not None else []

    def select_source(self, source: str) -> None:
        """Make `source` the only accepted steering source."""
        if source not in STEER_SOURCES:
            raise ConfigError(f'unknown steering source {source!r}; valid: '
                              f'{list(STEER_SOURCES)}')
        self.source = source

    @property
    def waiting_for(self) -> tuple[str, ...]:
        """Nodes (and the wheel's input) a pending trial still waits for (diagnostics)."""
        if self._pending is None:
            return ()
        return self.gate.missing() + (('steer_cmd from the human wheel',)
                                      if self._held_by_wheel else ()) + (
            () if self.streams_matched else ('its streams to be matched',))

    def blocked_on(self) -> tuple[tuple[str, str], ...]:
        """Lock-step, a trial running: (node, what) pairs the next step waits for.

        The inputs of the current driver instant (the publishers of ``steer_cmd`` and
        ``pedals`` in the topic table but the human sources: the virtual driver) and the
        step acknowledgements of the previous instant. Empty when nothing holds the
        vehicle (or not lock-step).
        """
        loop = self.loop
        if not self.params.lockstep or loop.trial is None or not loop.running:
            return ()
        out = []
        t_s = loop.trial.t0_s + loop.tick_index * loop.step_s
        for what in sorted(self._awaiting):
            name = 'steer_cmd' if what == 'steer' else what
            for node in topic(name).publishers:
                if node in HUMAN_SOURCES:       # real time only: never in a lock-step
                    continue
                out.append((node, f'{name} of t = {t_s:.3f} s'))
        n = loop.steps_per_sample
        k = loop.tick_index
        if not self._awaiting and k % n == 0:
            lagging = self.gate.lagging(k - n)
            out += [(node, f'step acknowledgement of tick {k - n}')
                    for node in _first_in_chain(lagging)]
        return tuple(out)

    @property
    def _wheel_gated(self) -> bool:
        """A trial start waits for the wheel: real time, `await_wheel`, human source."""
        p = self.params
        return not p.lockstep and p.await_wheel and self.source == 'human'

    def _waits_for_wheel(self, now_s: float) -> bool:
        """The start is wheel-gated and the wheel's input is missing or stale at `now_s`."""
        last = self._last_input_s
        self._held_by_wheel = self._wheel_gated and (
            last is None or now_s - last > self.params.timeouts_s['human'])
        return self._held_by_wheel

    # -- the loop ---------------------------------------------------------------------
    def _try_start(self, now_s: float) -> list[Output]:
        p = self._pending
        no_wheel = self._waits_for_wheel(now_s)
        if (p is None or p.index not in self._roads or not self.gate.all_ready() or no_wheel
                or not self.streams_matched):
            return []
        self._pending = None
        self.stats['trials'] += 1
        if not self._wheel_gated:
            self._last_input_s = None       # inputs before the start are not this trial's
        if not self.params.lockstep:      # tick 0 at the next timer callback (its phase)
            self._rt_start = p
            return []
        return [self._output(self.loop.start(p, self._roads[p.index]), now_s),
                *self._advance(now_s)]

    def _output(self, tick: Tick, now_s: float) -> Output:
        p = self.params
        trial = self.loop.trial.index if self.loop.trial else 0
        stale = not p.lockstep and (     # lock-step never runs without its input
            self._last_input_s is None or now_s - self._last_input_s > p.timeouts_s[self.source])
        if stale and tick.tick > 0:
            self.stats['stale_ticks'] += 1
        self.stats['ticks'] += 1
        sampled = tick.sample or tick.done
        if sampled and p.lockstep:
            self._awaiting = set()
            if self.source == 'virtual' and not tick.done:
                free = self.loop.trial is not None and self.loop.trial.speed_mps <= 0.0
                self._awaiting = {'steer', 'pedals'} if free and p.await_pedals else {'steer'}
        if tick.done:
            self.loop.stop()
        state = sampled or tick.tick % p.state_every == 0
        return Output(tick, trial, stale, state, sampled,
                      state and tick.tick % p.pose_every == 0)

    def _advance(self, now_s: float) -> list[Output]:
        """Lock-step: run until the next instant that needs the driver or the acks."""
        n = self.loop.steps_per_sample
        out = []
        while self.loop.running and not self._awaiting:
            k = self.loop.tick_index
            if k % n == 0 and not self.gate.acked_through(k - n):
                break
            out.append(self._output(self.loop.tick(), now_s))
        return out

    def on_timer(self, now_s: float) -> list[Output]:
        """Real time: integrate every step that is due, catching up after a hiccup.

        Tick 0 is stamped at a timer callback, so later callbacks fall half a step away from
        the tick boundaries and timer jitter below h/2 never changes the count.
        """
        if self._rt_start is not None:
            p, self._rt_start = self._rt_start, None
            first = self.loop.start(
                TrialSetup(p.index, now_s, p.speed_mps, p.initial_speed_mps, p.duration_s),
                self._roads[p.index])
            if self._wheel_gated:      # it started on the wheel: steer with it from tick 1
                self.loop.set_steer(*self._last_steer)
            return [self._output(first, now_s)]
        return self._catch_up(now_s, early=False)

    def _catch_up(self, now_s: float, *, early: bool) -> list[Output]:
        """Integrate the steps due by `now_s` (`early`: also the one `now_s` falls in).

        With ``tick_on_input`` the human's wheel frames clock the loop: each fresh frame runs
        one step at once (and the steps the wall clock says are due before it), so its
        angle reaches the published state without waiting up to one step for the timer; a
        frame that falls in a step an earlier frame already took runs the next one, up to
        `FRAME_LEAD` boundaries past the wall clock (the states are stamped on the step
        grid, at most 2 steps ahead). While frames flow the timer keeps one step behind
        them, so it never takes their steps; when they stop (none for 2 steps) it is the
        fallback and keeps real time.
        """
        trial = self.loop.trial
        if trial is None or not self.loop.running:
            return []
        n = (now_s - trial.t0_s) / self.loop.step_s
        flowing = (self.params.tick_on_input and self.source == 'human'
                   and self._last_input_s is not None
                   and now_s - self._last_input_s < 2.0 * self.loop.step_s)
        if early:       # one step per fresh frame, at least to the step it falls in
            target = min(max(self.loop.tick_index + 1, math.floor(n) + 1),
                         math.floor(n) + FRAME_LEAD)
        else:
            target = math.floor(n) - 1 if flowing else int(n + 0.5)
        due = target - self.loop.tick_index
        if due > 1 and not early:
            self.stats['overruns'] += 1
        out = []
        for _ in range(min(due, _MAX_CATCH_UP)):
            if not self.loop.running:
                break
            out.append(self._output(self.loop.tick(), now_s))
        return out


def _first_in_chain(lagging: tuple[str, ...]) -> tuple[str, ...]:
    """Of the lagging step nodes, those not merely waiting for another lagging one.

    A node that subscribes to a stream another lagging node publishes (the recorder to
    the monitor's ``lateral_error``, in the topic table) cannot acknowledge before that
    one, so it is not the one that does not answer. All of them if every one is excused.
    """
    def waits_for_another(node: str) -> bool:
        return any(node in t.subscribers and any(p in lagging and p != node
                                                 for p in t.publishers)
                   for t in TOPICS.values())

    first = tuple(n for n in lagging if not waits_for_another(n))
    return first or lagging
