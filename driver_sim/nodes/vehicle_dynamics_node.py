# SPDX-License-Identifier: Apache-2.0
"""Vehicle dynamics at 500 Hz: 2DOF bicycle + Appendix B, steering arbitration, lock-step.

Topics (relative): sub ``steer_cmd`` (SteerCommand; only the active source is accepted,
others are refused and counted), ``pedals``, ``road`` and ``trial`` (latched), ``step_ack``;
pub ``vehicle_state`` (every ``state_every_ticks`` ticks and at every driver instant),
``vehicle_state_sampled`` (driver instants), ``vehicle_pose`` (``pose_rate_hz``),
``torque_demand`` (with the states, when ``publish_torque``), ``/clock`` (accelerated),
``/diagnostics``. Service ``select_steering_source``.

``clock_mode: realtime`` integrates on a wall-clock timer and never waits (a human drives);
``accelerated`` is lock-step: at each driver instant it waits for the steer command (and in
free-speed trials with ``await_pedals`` the pedals) of that instant and for the
acknowledgements of the monitor and recorder, then runs as fast as the machine allows, so
the same seed gives the same data. When to step is `sim.vehicle_scheduler`'s decision; the
integration is `sim.vehicle_loop` over the core.
"""

from __future__ import annotations

from rclpy.clock import Clock as WallClock
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from driver_sim.io.node_schema import VEHICLE_DYNAMICS
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    Diagnostics,
    RunFilter,
    declare_clock_mode,
    declare_param,
    declare_vehicle,
    publisher,
    run_node,
    subscription,
)
from driver_sim.nodes.matching import StreamMatching
from driver_sim.sim.lockstep import LockStepGate
from driver_sim.sim.vehicle_loop import TrialSetup, VehicleLoop
from driver_sim.sim.vehicle_scheduler import Output, SchedulerParams, VehicleScheduler
from driver_sim_msgs.msg import Pedals, Road, SteerCommand, StepAck, TrialEvent
from driver_sim_msgs.srv import SelectSteeringSource

SOURCES = {'human': SteerCommand.SOURCE_HUMAN, 'virtual': SteerCommand.SOURCE_VIRTUAL}
_NAMES = {v: k for k, v in SOURCES.items()}


class VehicleDynamicsNode(Node):
    """Wire topics to a VehicleScheduler; integration and timing are in sim/ and core."""

    def __init__(self) -> None:
        super().__init__('vehicle_dynamics')
        vehicle = declare_vehicle(self)
        own = VEHICLE_DYNAMICS
        rate = declare_param(self, own['rate_hz'])
        self._mode = declare_clock_mode(self)
        self._run = RunFilter(self)
        # the driver's T (DriverParams.sample_period_s), under the vehicle's own name
        period = declare_param(self, own['driver_period_s'])
        names = (declare_param(self, own['lockstep_ready_nodes']),
                 declare_param(self, own['lockstep_step_nodes']))
        params = SchedulerParams(
            lockstep=self._mode == 'accelerated',
            source=declare_param(self, own['steer_source'], read_only=False),
            timeouts_s={'human': declare_param(self, own['steer_timeout_s']),
                        'virtual': declare_param(self, own['virtual_steer_timeout_s'])},
            state_every=declare_param(self, own['state_every_ticks']),
            pose_every=max(1, round(rate / declare_param(self, own['pose_rate_hz']))),
            **{k: declare_param(self, own[k]) for k in (
                'tick_on_input', 'await_pedals', 'await_wheel', 'auto_start',
                'fixed_speed_mps')})
        self._torque = declare_param(self, own['publish_torque'])
        gate = LockStepGate(*(tuple(n.strip() for n in s.split(',')) for s in names))
        self._sched = VehicleScheduler(VehicleLoop(vehicle, 1.0 / rate, period), gate, params)
        mode = self._mode
        self._pub = publisher(self, 'vehicle_state', mode)
        self._pub_sampled = publisher(self, 'vehicle_state_sampled', mode)
        self._pub_pose = publisher(self, 'vehicle_pose', mode)
        self._pub_torque = publisher(self, 'torque_demand', mode)
        self._pub_clock = publisher(self, '/clock', mode)
        subscription(self, 'steer_cmd', self._on_steer, mode)
        subscription(self, 'pedals', self._on_pedals, mode)
        subscription(self, 'road', self._on_road, mode)
        subscription(self, 'trial', self._on_trial, mode)
        subscription(self, 'step_ack', self._on_ack, mode)
        self.create_service(SelectSteeringSource, 'select_steering_source', self._on_select)
        self._matching = StreamMatching(self)          # no trial before its streams match
        self._sched.streams_matched = self._matching.matched
        self._matching.when_matched(lambda: self._publish(
            self._sched.on_streams_matched(now_s=self._now())))
        Diagnostics(self, 'vehicle_dynamics', self._diagnostics, run=self._run)
        if self._mode == 'realtime':
            self.create_timer(1.0 / rate, self._on_timer, clock=self._wall)

    _wall = WallClock()

    def _now(self) -> float:
        return self._wall.now().nanoseconds * 1e-9

    def _on_steer(self, msg: SteerCommand) -> None:
        out = self._sched.on_steer(_NAMES.get(msg.source, str(msg.source)),
                                   msg.steer_wheel_angle_rad, msg.steer_wheel_rate_radps,
                                   stamp_s=convert.seconds(msg.header.stamp), stale=msg.stale,
                                   now_s=self._now())
        if out is None:
            self.get_logger().warning(f'refused steer_cmd from source {msg.source} (active: '
                                      f'{self._sched.source})', throttle_duration_sec=2.0)
            return
        self._publish(out)

    def _on_pedals(self, msg: Pedals) -> None:
        self._publish(self._sched.on_pedals(msg.throttle_ratio, msg.brake_ratio,
                                            stamp_s=convert.seconds(msg.header.stamp),
                                            stale=msg.stale, now_s=self._now()))

    def _on_road(self, msg: Road) -> None:
        self._publish(self._sched.on_road(msg.trial_index, convert.road_from_msg(msg),
                                          now_s=self._now()))

    def _on_trial(self, msg: TrialEvent) -> None:
        info = convert.trial_from_msg(msg)
        if not self._run.accepts(info):
            return
        setup = TrialSetup(info.trial_index, info.start_time_s, info.speed_mps,
                           info.initial_speed_mps, info.time_limit_s)
        self._publish(self._sched.on_trial(info.event, setup, now_s=self._now()))

    def _on_ack(self, msg: StepAck) -> None:
        self._publish(self._sched.on_ack(msg.node_name, msg.trial_index, msg.tick, msg.status,
                                         now_s=self._now()))

    def _on_timer(self) -> None:
        self._publish(self._sched.on_timer(self._now()))

    def _on_select(self, request, response):  # noqa: ANN001, ANN201 (rclpy service types)
        if request.source not in _NAMES:
            response.success = False
            response.message = f'unknown source {request.source}; valid: {SOURCES}'
            return response
        self._sched.select_source(_NAMES[request.source])
        response.success, response.message = True, f'steering source is {self._sched.source}'
        self.get_logger().info(response.message)
        return response

    def _publish(self, outputs: list[Output]) -> None:
        for out in outputs:
            if not out.state:
                continue
            tick = out.tick
            msg = convert.vehicle_state(tick.state, t_s=tick.t_s, trial_index=out.trial_index,
                                        tick=tick.tick, steer_rad=tick.steer_rad,
                                        throttle=tick.throttle, accel_mps2=tick.accel_mps2,
                                        stale=out.stale, done=tick.done)
            self._pub.publish(msg)
            if out.sampled:
                self._pub_sampled.publish(msg)
                if self._mode == 'accelerated':
                    self._pub_clock.publish(Clock(clock=msg.header.stamp))
            if out.pose:
                self._pub_pose.publish(convert.pose(tick.state, t_s=tick.t_s))
            if self._torque:
                self._pub_torque.publish(convert.torque_demand(tick.torque_nm, t_s=tick.t_s))

    def _diagnostics(self) -> tuple[int, str, dict[str, object]]:
        stats = self._sched.stats
        stale = stats['stale_ticks'] > 0 and self._sched.loop.running
        level = 1 if stale or stats['refused_steer'] else 0
        waiting = self._sched.waiting_for
        text = f', waiting for {", ".join(waiting)}' if waiting else ''
        streams = self._matching.unmatched()
        if streams:
            text += f' (unmatched: {"; ".join(streams)})'
        blocked = self._sched.blocked_on()      # a stalled lock-step: who does not answer
        values: dict[str, object] = dict(stats)
        if blocked:
            text += ', lock-step waits for ' + ', '.join(f'{what} from {node}'
                                                         for node, what in blocked)
            values['waiting_for_nodes'] = ','.join(dict.fromkeys(n for n, _ in blocked))
        return level, f'{self._mode}, source {self._sched.source}{text}', values


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim vehicle_dynamics``."""
    run_node(VehicleDynamicsNode, 'vehicle_dynamics', args)
