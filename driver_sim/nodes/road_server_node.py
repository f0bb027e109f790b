# SPDX-License-Identifier: Apache-2.0
"""Road server: builds a road and publishes it latched, with its edges for visualisation.

Topics (relative): pub ``road`` (driver_sim_msgs/Road), ``road_markers``
(visualization_msgs/MarkerArray), ``road_path`` (nav_msgs/Path), all reliable + transient
local; sub ``trial`` (TrialEvent, latched): a trial start whose metadata has a ``road``
spec replaces the road (experiment runner).
"""

from __future__ import annotations

import dataclasses

from rclpy.node import Node

from driver_sim.io.node_schema import ROAD_SERVER
from driver_sim.io.param_schema import ROAD, VEHICLE
from driver_sim.io.road_spec import RoadSpec, build_road
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    Diagnostics,
    RunFilter,
    declare_group,
    declare_param,
    publisher,
    run_node,
    subscription,
)
from driver_sim_msgs.msg import TrialEvent


class RoadServerNode(Node):
    """Publish the road of the parameters, and of every trial start."""

    def __init__(self) -> None:
        super().__init__('road_server')
        self._vehicle_width = declare_param(self, VEHICLE['vehicle_width_m'])
        publish_now = declare_param(self, ROAD_SERVER['publish_on_start'])
        self._spec: RoadSpec = declare_group(self, ROAD)
        self._run = RunFilter(self)
        self._pub = publisher(self, 'road', 'realtime')      # latched: mode-independent
        self._markers = publisher(self, 'road_markers', 'realtime')
        self._path = publisher(self, 'road_path', 'realtime')
        self._published = 0
        self._last = ''
        Diagnostics(self, 'road_server', lambda: (0, self._last, {
            'roads': self._published}), run=self._run)
        subscription(self, 'trial', self._on_trial, 'realtime')
        if publish_now:
            self._publish(self._spec, trial_index=0, t_s=0.0)

    def _on_trial(self, msg: TrialEvent) -> None:
        info = convert.trial_from_msg(msg)
        if not self._run.accepts(info):
            return
        if info.event != 'start' or info.road is None:
            return
        spec = dataclasses.replace(self._spec, **info.road)
        self._publish(spec, trial_index=info.trial_index, t_s=info.start_time_s)

    def _publish(self, spec: RoadSpec, *, trial_index: int, t_s: float) -> None:
        road = build_road(spec)
        self._pub.publish(convert.road_msg(road, trial_index=trial_index,
                                           vehicle_width_m=self._vehicle_width, t_s=t_s))
        self._markers.publish(convert.road_markers(road, t_s=t_s))
        self._path.publish(convert.road_path(road, t_s=t_s))
        self._published += 1
        self._last = f'trial {trial_index}: {road.name}, {road.length_m:.0f} m'
        self.get_logger().info(f'published road for {self._last}')


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim road_server``."""
    run_node(RoadServerNode, 'road_server', args)
