# SPDX-License-Identifier: Apache-2.0
"""Vehicle dynamics at 500 Hz: 2DOF bicycle + Appendix B, steering arbitration, lock-step.

Topics (relative): sub ``steer_cmd`` (SteerCommand; only the active source is accepted,
others are refused and counted), ``pedals``, ``road`` and ``trial`` (latched), ``step_ack``;
pub ``vehicle_state`` (every ``state_every_ticks`` ticks and at every driver instant),
``vehicle_state_sampled`` (driver instants), ``vehicle_pose`` (``pose_rate_hz``),
``torque_demand`` (with the states, when ``publish_torque``), ``/clock`` (accelerated),
``/diagnostics``. Service ``select_steering_source``.

``clock_mode: realtime`` integrates on a wall-clock timer and never waits (a human drives);
``accelerated`` is lock-step: at each driver instant it waits for the steer command of that
instant and for the acknowledgements of the monitor and recorder, then runs as fast as the
machine allows, so the same seed gives the same data.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock as WallClock
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from driver_sim.errors import ConfigError
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    ACK_QOS,
    ACK_TOPIC,
    LATCHED_QOS,
    Diagnostics,
    declare,
    declare_clock_mode,
    declare_vehicle,
    run_node,
    stream_qos,
)
from driver_sim.sim.lockstep import LockStepGate
from driver_sim.sim.vehicle_loop import Tick, TrialSetup, VehicleLoop
from driver_sim_msgs.msg import (
    Pedals,
    Road,
    SteerCommand,
    StepAck,
    TorqueDemand,
    TrialEvent,
    VehicleState,
)
from driver_sim_msgs.srv import SelectSteeringSource

SOURCES = {'human': SteerCommand.SOURCE_HUMAN, 'virtual': SteerCommand.SOURCE_VIRTUAL}


class VehicleDynamicsNode(Node):
    """Wire topics to a VehicleLoop; the integration itself is in the core."""

    def __init__(self) -> None:
        super().__init__('vehicle_dynamics')
        vehicle = declare_vehicle(self)
        rate = declare(self, 'rate_hz', 500.0, 'integration rate [Hz]', low=10.0, high=5000.0)
        self._mode = declare_clock_mode(self)
        period = declare(self, 'driver_period_s', 0.05, 'driver sample period T [s]',
                         low=0.001, high=0.5)
        self._fixed_speed = declare(self, 'fixed_speed_mps', 20.0,
                                    'standalone speed [m/s]; 0 = pedals', low=0.0, high=100.0)
        source = declare(self, 'steer_source', 'virtual', 'human | virtual', read_only=False)
        if source not in SOURCES:
            raise ConfigError(f'steer_source must be one of {list(SOURCES)}, got {source!r}')
        self._source = SOURCES[source]
        self._timeouts = {
            SteerCommand.SOURCE_HUMAN: declare(self, 'steer_timeout_s', 0.02,
                                               'wheel input stale after [s]', low=0.001,
                                               high=10.0),
            SteerCommand.SOURCE_VIRTUAL: declare(self, 'virtual_steer_timeout_s', 0.12,
                                                 'virtual driver stale after [s]', low=0.001,
                                                 high=10.0)}
        self._pose_every = max(1, round(rate / declare(self, 'pose_rate_hz', 50.0,
                                                       'pose rate [Hz]', low=1.0, high=500.0)))
        self._torque = declare(self, 'publish_torque', True, 'publish torque_demand')
        self._state_every = declare(
            self, 'state_every_ticks', 1, 'publish vehicle_state every N integration steps '
            '(1 = every step; driver instants are always published)', low=1, high=1000)
        self._auto = declare(self, 'auto_start', True, 'start when a road arrives (standalone)')
        self._await_pedals = declare(
            self, 'await_pedals', False, 'accelerated free-speed trials: also wait for the '
            "virtual driver's pedals at each driver instant")
        self._tick_on_input = declare(
            self, 'tick_on_input', True, 'real time, human wheel: run the step a wheel frame '
            'falls in at once instead of at the next timer tick')
        names = (declare(self, 'lockstep_ready_nodes', '', 'comma-separated'),
                 declare(self, 'lockstep_step_nodes', '', 'comma-separated'))
        self._gate = LockStepGate(*(tuple(n.strip() for n in s.split(',')) for s in names))
        self._loop = VehicleLoop(vehicle, 1.0 / rate, period)
        if self._loop.steps_per_sample % self._state_every:
            raise ConfigError(f'state_every_ticks ({self._state_every}) must divide the '
                              f'{self._loop.steps_per_sample} steps of a driver period')
        qos = stream_qos(self._mode)
        self._pub = self.create_publisher(VehicleState, 'vehicle_state', qos)
        self._pub_sampled = self.create_publisher(VehicleState, 'vehicle_state_sampled', qos)
        self._pub_pose = self.create_publisher(PoseStamped, 'vehicle_pose', 10)
        self._pub_torque = self.create_publisher(TorqueDemand, 'torque_demand', qos)
        self._pub_clock = self.create_publisher(Clock, '/clock', 10)
        self.create_subscription(SteerCommand, 'steer_cmd', self._on_steer, qos)
        self.create_subscription(Pedals, 'pedals', self._on_pedals, qos)
        self.create_subscription(Road, 'road', self._on_road, LATCHED_QOS)
        self.create_subscription(TrialEvent, 'trial', self._on_trial, LATCHED_QOS)
        self.create_subscription(StepAck, ACK_TOPIC, self._on_ack, ACK_QOS)
        self.create_service(SelectSteeringSource, 'select_steering_source', self._on_select)
        self._roads: dict[int, object] = {}
        self._pending: TrialSetup | None = None
        self._rt_start: TrialSetup | None = None   # real time: start at the next tick
        self._awaiting: set[str] = set()   # accelerated: inputs of this instant not yet in
        self._last_steer_wall: float | None = None
        self._stats = {'ticks': 0, 'overruns': 0, 'stale_ticks': 0, 'refused_steer': 0,
                       'stale_pedals': 0, 'trials': 0}
        Diagnostics(self, 'vehicle_dynamics', self._diagnostics)
        if self._mode == 'realtime':
            self.create_timer(1.0 / rate, self._on_timer, clock=self._wall)

    _wall = WallClock()

    def _now(self) -> float:
        return self._wall.now().nanoseconds * 1e-9

    # -- inputs -----------------------------------------------------------------------
    def _on_steer(self, msg: SteerCommand) -> None:
        if msg.source != self._source:
            self._stats['refused_steer'] += 1
            self.get_logger().warning(f'refused steer_cmd from source {msg.source} (active: '
                                      f'{self._source})', throttle_duration_sec=2.0)
            return
        if msg.stale:      # the source lost its own input: keep holding the last angle
            return
        self._loop.set_steer(msg.steer_wheel_angle_rad, msg.steer_wheel_rate_radps)
        self._last_steer_wall = self._now()
        if (self._tick_on_input and self._mode == 'realtime'
                and msg.source == SteerCommand.SOURCE_HUMAN and self._rt_start is None):
            self._catch_up(self._last_steer_wall, early=True)
        self._arrived('steer', msg.header.stamp)

    def _on_pedals(self, msg: Pedals) -> None:
        if msg.stale:        # the bridge lost the pedals: hold the last values, count it
            self._stats['stale_pedals'] += 1
            return
        self._loop.set_pedals(msg.throttle_ratio, msg.brake_ratio)
        self._arrived('pedals', msg.header.stamp)

    def _arrived(self, what: str, stamp_msg: object) -> None:
        """Accelerated: an input of the awaited instant is in; go on when all are."""
        if what not in self._awaiting or self._loop.trial is None:
            return
        expected = self._loop.trial.t0_s + self._loop.tick_index * self._loop.step_s
        if abs(convert.seconds(stamp_msg) - expected) < 1e-6:
            self._awaiting.discard(what)
            if not self._awaiting:
                self._advance()

    def _on_road(self, msg: Road) -> None:
        self._roads = {msg.trial_index: convert.road_from_msg(msg)}
        if self._auto and self._pending is None and self._loop.trial is None:
            self._pending = TrialSetup(msg.trial_index, self._now(), self._fixed_speed, 20.0, 0.0)
            self._gate.reset(msg.trial_index)
        self._try_start()

    def _on_trial(self, msg: TrialEvent) -> None:
        meta = convert.trial_from_msg(msg)
        self._auto = False
        if meta['event'] == 'end':
            self._loop.stop()
            self._pending = None
            return
        t0 = meta['start_time_s'] if self._mode == 'accelerated' else self._now()
        self._pending = TrialSetup(meta['trial_index'], t0, meta['speed_mps'],
                                   float(meta.get('initial_speed_mps', 20.0)),
                                   float(meta.get('duration_s', 0.0)))
        self._gate.reset(meta['trial_index'])
        self._try_start()

    def _on_ack(self, msg: StepAck) -> None:
        self._gate.on_ack(msg.node_name, msg.trial_index, msg.tick, msg.status)
        if self._pending is not None:
            self._try_start()
        elif self._mode == 'accelerated' and not self._awaiting:
            self._advance()

    def _on_select(self, request, response):  # noqa: ANN001, ANN201 (rclpy service types)
        names = {v: k for k, v in SOURCES.items()}
        if request.source not in names:
            response.success = False
            response.message = f'unknown source {request.source}; valid: {SOURCES}'
            return response
        self._source = request.source
        response.success, response.message = True, f'steering source is {names[self._source]}'
        self.get_logger().info(response.message)
        return response

    # -- the loop ---------------------------------------------------------------------
    def _try_start(self) -> None:
        p = self._pending
        if p is None or p.index not in self._roads or not self._gate.all_ready():
            return
        self._pending = None
        self._stats['trials'] += 1
        self._last_steer_wall = None
        if self._mode == 'realtime':      # tick 0 at the next timer callback (its phase)
            self._rt_start = p
            return
        self._publish(self._loop.start(p, self._roads[p.index]))
        self._advance()

    def _publish(self, out: Tick) -> None:
        trial = self._loop.trial.index if self._loop.trial else 0
        stale = self._mode == 'realtime' and (   # lock-step never runs without its input
            self._last_steer_wall is None or
            self._now() - self._last_steer_wall > self._timeouts[self._source])
        if stale and out.tick > 0:
            self._stats['stale_ticks'] += 1
        self._stats['ticks'] += 1
        publish = out.sample or out.done or out.tick % self._state_every == 0
        if not publish:
            return
        msg = convert.vehicle_state(out.state, t_s=out.t_s, trial_index=trial, tick=out.tick,
                                    steer_rad=out.steer_rad, throttle=out.throttle,
                                    accel_mps2=out.accel_mps2, stale=stale, done=out.done)
        self._pub.publish(msg)
        if out.sample or out.done:
            self._pub_sampled.publish(msg)
            if self._mode == 'accelerated':
                self._pub_clock.publish(Clock(clock=msg.header.stamp))
                self._awaiting = set()
                if self._source == SteerCommand.SOURCE_VIRTUAL and not out.done:
                    free = self._loop.trial is not None and self._loop.trial.speed_mps <= 0.0
                    self._awaiting = {'steer', 'pedals'} if free and self._await_pedals \
                        else {'steer'}
        if out.tick % self._pose_every == 0:
            self._pub_pose.publish(convert.pose(out.state, t_s=out.t_s))
        if self._torque:
            self._pub_torque.publish(convert.torque_demand(out.torque_nm, t_s=out.t_s))
        if out.done:
            self._loop.stop()

    def _advance(self) -> None:
        """Accelerated: run until the next instant that needs the driver or the acks."""
        n = self._loop.steps_per_sample
        while self._loop.running and not self._awaiting:
            k = self._loop.tick_index
            if k % n == 0 and not self._gate.acked_through(k - n):
                return
            self._publish(self._loop.tick())

    def _on_timer(self) -> None:
        """Real time: integrate every step that is due, catching up after a hiccup.

        Tick 0 is stamped at a timer callback, so later callbacks fall half a step away from
        the tick boundaries and timer jitter below h/2 never changes the count.
        """
        now = self._now()
        if self._rt_start is not None:
            p, self._rt_start = self._rt_start, None
            self._publish(self._loop.start(
                TrialSetup(p.index, now, p.speed_mps, p.initial_speed_mps, p.duration_s),
                self._roads[p.index]))
            return
        self._catch_up(now, early=False)

    def _catch_up(self, now: float, *, early: bool) -> None:
        """Integrate the steps due by `now` (`early`: also the one `now` falls in).

        With ``tick_on_input`` the human's wheel frames drive the steps: each frame runs the
        step it falls in at once, so its angle reaches the published state without waiting
        up to one step for the timer, and while frames flow the timer keeps one step behind
        so as not to take their steps. When the frames stop, the timer keeps real time.
        """
        trial = self._loop.trial
        if trial is None or not self._loop.running:
            return
        n = (now - trial.t0_s) / self._loop.step_s
        flowing = (self._tick_on_input and self._source == SteerCommand.SOURCE_HUMAN
                   and self._last_steer_wall is not None
                   and now - self._last_steer_wall < 2.0 * self._loop.step_s)
        if early:
            target = math.floor(n) + 1
        else:
            target = math.floor(n) - 1 if flowing else int(n + 0.5)
        due = target - self._loop.tick_index
        if due > 1 and not early:
            self._stats['overruns'] += 1
        for _ in range(min(due, 50)):
            if not self._loop.running:
                break
            self._publish(self._loop.tick())

    def _diagnostics(self) -> tuple[int, str, dict[str, object]]:
        stale = self._stats['stale_ticks'] > 0 and self._loop.running
        level = 1 if stale or self._stats['refused_steer'] else 0
        waiting = f' waiting for {self._gate.missing()}' if self._pending else ''
        return level, f'{self._mode}, source {self._source}{waiting}', dict(self._stats)


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim vehicle_dynamics``."""
    run_node(VehicleDynamicsNode, 'vehicle_dynamics', args)
