# SPDX-License-Identifier: Apache-2.0
"""Driver display: the subject's first-person view (thesis sections 2.1.2, 2.1.3, 2.1.5).

Topics (relative): sub ``road``, ``trial`` (latched), ``vehicle_state`` (the stream's QoS
with a history of 1: only the newest matters); pub ``frame_timing`` (FrameTiming, every
presented frame), ``/diagnostics`` (1 Hz: rate, state age, a warning below 50 Hz).
Parameters: the fields of `driver_sim.display.params.DisplayParams` (``display``:
window | offscreen | none, ``width_px``, ``hfov_rad``, ``frame_rate_hz``, ...).

The node drives its own loop: it serves the callbacks until the next frame is due, then
draws it (`driver_sim.display.view.DriverView`). Sound and desk/joystick input hook in
through `DriverDisplayNode.frame_hooks` (called after each frame with the node and the
frame's record) and `DriverDisplayNode.engine` (the window, for its input events).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from driver_sim.display.params import DisplayParams
from driver_sim.display.view import DriverView, FrameRecord
from driver_sim.io.param_schema import ParamGroup, fields_of
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    Diagnostics,
    declare_clock_mode,
    declare_group,
    publisher,
    run_node,
    subscription,
)
from driver_sim_msgs.msg import Road, TrialEvent, VehicleState

#: Every DisplayParams field is a parameter of the node.
DISPLAY = ParamGroup('display', fields_of(DisplayParams), lambda v: DisplayParams(**v))

#: Callbacks served without waiting before each frame (one each: state, trial, road, timer).
_READY_PER_FRAME = 4

#: Called after each frame: ``hook(node, record)`` (sound, desk input).
FrameHook = Callable[['DriverDisplayNode', FrameRecord], None]


class DriverDisplayNode(Node):
    """Wire road, trial events and vehicle states through a DriverView."""

    def __init__(self) -> None:
        super().__init__('driver_display')
        mode = declare_clock_mode(self)
        self.params: DisplayParams = declare_group(self, DISPLAY)
        self.engine: Any = None
        if self.params.display != 'none':
            from driver_sim.display.engine import Engine  # Panda3D only when drawing
            self.engine = Engine(self.params)
        self.view = DriverView(self.params, self.engine)
        self.frame_hooks: list[FrameHook] = []
        self._trials: dict[int, int | None] = {}          # trial -> road seed
        self._road: Road | None = None
        self._pub = publisher(self, 'frame_timing', mode)
        subscription(self, 'road', self._on_road, mode)
        subscription(self, 'trial', self._on_trial, mode)
        subscription(self, 'vehicle_state', self._on_state, mode, newest_only=True)
        self.period_s = 1.0 / self.params.frame_rate_hz
        self._next = time.monotonic()
        Diagnostics(self, 'driver_display', self.view.stats.summary)

    def _now(self) -> float:
        return float(self.get_clock().now().nanoseconds) * 1e-9

    def _on_road(self, msg: Road) -> None:
        self._road = msg
        self._build()

    def _build(self) -> None:
        msg = self._road
        if msg is None:
            return
        road = convert.road_from_msg(msg)
        seed = self._trials.get(msg.trial_index)
        if seed is None:                          # standalone: the road's own record
            seed = road.metadata.get('seed')
        self.view.set_road(road, msg.trial_index, None if seed is None else int(seed))

    def _on_trial(self, msg: TrialEvent) -> None:
        info = convert.trial_from_msg(msg)
        if info.event == 'start' and self._trials.get(info.trial_index) != info.road_seed:
            self._trials[info.trial_index] = info.road_seed
            if self._road is not None and self._road.trial_index == info.trial_index:
                self._build()
        self.view.on_trial(info, self._now())

    def _on_state(self, msg: VehicleState) -> None:
        self.view.on_state(convert.view_state(msg), msg.trial_done)

    def spin_frame(self, executor: Any, _nodes: list[Node]) -> None:
        """One turn of the loop: callbacks until the frame is due (and those ready now,
        when drawing is late), then the frame."""
        now = time.monotonic()
        while now < self._next:
            executor.spin_once(timeout_sec=min(self._next - now, 0.1))
            now = time.monotonic()
        for _ in range(_READY_PER_FRAME):
            executor.spin_once(timeout_sec=0.0)
        self._next = max(self._next + self.period_s, now - self.period_s)   # no bursts
        record = self.view.frame(self._now())
        if self.engine is not None:
            self._pub.publish(convert.frame_timing(record))
        for hook in self.frame_hooks:
            hook(self, record)
        if self.engine is not None and self.engine.closed():
            raise KeyboardInterrupt       # the window was closed: stop like Ctrl-C

    def close(self) -> None:
        """Close the window (ShowBase)."""
        if self.engine is not None:
            self.engine.close()


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim driver_display``."""
    run_node(DriverDisplayNode, 'driver_display', args,
             spin=lambda ex, nodes: nodes[0].spin_frame(ex, nodes),
             executor=SingleThreadedExecutor)     # keep-last-1 kept (see run_nodes)
