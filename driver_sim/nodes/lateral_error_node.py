# SPDX-License-Identifier: Apache-2.0
"""Lateral-error monitor: Appendix D online at the vehicle rate, lane buzzer, running p95.

Topics (relative): sub ``road``, ``trial`` (latched), ``vehicle_state``; pub
``lateral_error`` (LateralError, one per vehicle state), ``step_ack`` (accelerated mode:
ready per trial, then every driver instant), ``/diagnostics``.
"""

from __future__ import annotations

from rclpy.node import Node

from driver_sim.core.lateral_error import IntrinsicLateralError
from driver_sim.core.trial_summary import RunningTrialSummary, counted_samples
from driver_sim.io.node_schema import LATERAL_ERROR
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    Diagnostics,
    RunFilter,
    declare_clock_mode,
    declare_param,
    publisher,
    run_node,
    subscription,
)
from driver_sim.nodes.matching import StreamMatching
from driver_sim.sim.trial_readiness import TrialReadiness
from driver_sim_msgs.msg import Road, TrialEvent, VehicleState


class LateralErrorNode(Node):
    """Wire vehicle states through an IntrinsicLateralError."""

    def __init__(self) -> None:
        super().__init__('lateral_error_monitor')
        self._mode = declare_clock_mode(self)
        self._ack_every = declare_param(self, LATERAL_ERROR['ack_every_ticks'])
        pct = declare_param(self, LATERAL_ERROR['percentile'])
        self._run = RunFilter(self)
        mode = self._mode
        self._pub = publisher(self, 'lateral_error', mode)
        self._ack = publisher(self, 'step_ack', mode)
        subscription(self, 'road', self._on_road, mode)
        subscription(self, 'trial', self._on_trial, mode)
        subscription(self, 'vehicle_state', self._on_state, mode)
        self._matching = StreamMatching(self)
        self._road = None
        self._road_trial = -1
        self._vehicle_width = 2.0
        self._tracker: IntrinsicLateralError | None = None
        self._last_t: float | None = None
        self._trial = TrialReadiness()
        self._stats = RunningTrialSummary(pct)
        self._counts = {'states': 0, 'departures': 0}
        Diagnostics(self, 'lateral_error_monitor', lambda: (
            0, f'trial {self._road_trial}', {
                **self._counts,
                'p95_lateral_error_m': self._stats.p_lateral_error_m,
                'buzzer_time_s': self._stats.buzzer_time_s}), run=self._run)

    def _on_road(self, msg: Road) -> None:
        self._road, self._road_trial = convert.road_from_msg(msg), msg.trial_index
        self._vehicle_width = msg.vehicle_width_m
        self._tracker, self._last_t = None, None
        self._stats.reset()
        if self._trial.on_road(msg.trial_index):
            self._ready()

    def _on_trial(self, msg: TrialEvent) -> None:
        info = convert.trial_from_msg(msg)
        if not self._run.accepts(info):
            return
        if info.event == 'start' and self._trial.on_start(info):
            self._ready()

    def _ready(self) -> None:
        """Road and start event (its warm-up) in, and the streams matched: the vehicle may
        start the trial."""
        ack = convert.ack(node_name=self.get_name(), trial_index=self._trial.index, tick=0,
                          status='ready', t_s=0.0)
        self._matching.when_matched(lambda: self._ack.publish(ack))

    def _on_state(self, msg: VehicleState) -> None:
        if self._road is None or msg.trial_index != self._road_trial:
            return
        t = convert.seconds(msg.header.stamp)
        if msg.tick == 0 or self._tracker is None:
            self._tracker = IntrinsicLateralError.from_pose(self._road, msg.x_m, msg.y_m)
            self._t0, self._last_t = t, t
            self._stats.reset()
        dt = t - self._last_t
        self._last_t = t
        sample = self._tracker.update(msg.lateral_velocity_mps, msg.yaw_rad, msg.speed_mps, dt)
        width = self._road.local(sample.s_m)[2]
        margin = (width - self._vehicle_width) / 2.0     # lane_margin_m, section 2.1.6
        out = abs(sample.lateral_error_m) > margin       # lane_departure
        info = self._trial.info(msg.trial_index)     # None standalone: no warm-up
        warm = not counted_samples(t, self._t0, info.warmup_s if info is not None else 0.0)
        if not warm:
            self._stats.add(t, sample.lateral_error_m, sample.heading_error_rad, out,
                            msg.steer_wheel_angle_rad)
        self._counts['states'] += 1
        self._counts['departures'] += out
        self._pub.publish(convert.lateral_error(
            sample, stamp_msg=msg.header.stamp, width_m=width, margin_m=margin, departure=out,
            p95_e_m=self._stats.p_lateral_error_m,
            p95_heading_rad=self._stats.p_heading_error_rad,
            buzzer_time_s=self._stats.buzzer_time_s, warmup=warm))
        if self._mode == 'accelerated' and (msg.tick % self._ack_every == 0 or msg.trial_done):
            self._ack.publish(convert.ack(node_name=self.get_name(), trial_index=msg.trial_index,
                                          tick=msg.tick, status='step', t_s=t))


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim lateral_error_monitor``."""
    run_node(LateralErrorNode, 'lateral_error_monitor', args)
