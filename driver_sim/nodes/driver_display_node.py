# SPDX-License-Identifier: Apache-2.0
"""Driver display: the subject's first-person view (thesis sections 2.1.2, 2.1.3, 2.1.5).

Topics (relative): sub ``road``, ``trial`` (latched), ``vehicle_state`` (the stream's QoS
with a history of 1: only the newest matters), ``lateral_error`` (the buzzer); pub
``frame_timing`` (FrameTiming, every presented frame), ``step_ack`` (``ready`` once a trial's
road is on screen; ``aborted`` on Esc or the window's close button), ``steer_cmd`` and
``pedals`` (``input: desk|joystick``), ``/diagnostics`` (1 Hz: rate, state age, a warning
below 50 Hz). Parameters: the fields of `driver_sim.display.params.DisplayParams`
(``display``: window | offscreen | none, ``width_px``, ``hfov_rad``, ``frame_rate_hz``, ...),
``input`` and ``desk_script`` (`display.session_io.InputParams`), ``sound.*``, ``audio*``,
``desk.*``, ``joystick.*`` (`nodes.display_io`).

The node drives its own loop: it serves the callbacks until the next frame is due, then
draws it (`driver_sim.display.view.DriverView`) and hands the frame to the session logic
(`driver_sim.display.session_io.DisplaySession`: readiness, sound, desk input, abort).
More per-frame work hooks in through `DriverDisplayNode.frame_hooks`. After an abort the
node stops drawing and waits to be stopped by the runner (standalone: it exits).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from driver_sim.display.params import DisplayParams
from driver_sim.display.session_io import ABORT_REASONS
from driver_sim.display.view import DriverView, FrameRecord
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    Diagnostics,
    RunFilter,
    declare_clock_mode,
    declare_group,
    publisher,
    run_node,
    subscription,
)
from driver_sim.nodes.display_io import display_session
from driver_sim.nodes.display_params import DISPLAY
from driver_sim_msgs.msg import Road, TrialEvent, VehicleState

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
        self._run = RunFilter(self)       # trial events of this run only (run_id)
        self.engine: Any = None
        if self.params.display != 'none':
            from driver_sim.display.engine import Engine  # Panda3D only when drawing
            self.engine = Engine(self.params)
        self.view = DriverView(self.params, self.engine)
        self.frame_hooks: list[FrameHook] = []
        self._trials: dict[int, int | None] = {}          # trial -> road seed
        self._road: Road | None = None
        self._pub = publisher(self, 'frame_timing', mode)
        self._ack = publisher(self, 'step_ack', mode)
        self.session, self._closers = display_session(self, self.view, self.engine)
        subscription(self, 'road', self._on_road, mode)
        subscription(self, 'trial', self._on_trial, mode)
        subscription(self, 'vehicle_state', self._on_state, mode, newest_only=True)
        self.period_s = 1.0 / self.params.frame_rate_hz
        self._next = time.monotonic()
        self.aborted: str | None = None
        Diagnostics(self, 'driver_display', self._diagnostics, run=self._run)

    def _diagnostics(self) -> tuple[int, str, dict[str, Any]]:
        level, text, values = self.view.stats.summary()
        extra = {k: v for c in self._closers for k, v in c.diagnostics().items()}
        return level, text, {**values, **extra, 'aborted': self.aborted or ''}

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
        if not self._run.accepts(info):
            return
        if info.event == 'start':
            self.session.on_start(info.trial_index)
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
        if self.aborted is not None:      # drawing stopped: wait for the runner to stop us
            executor.spin_once(timeout_sec=0.1)
            return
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
        up = self.session.on_frame(record, self._now())
        if up is not None:                # its road is on screen: the trial may start
            self._send('ready', up)
        for hook in self.frame_hooks:
            hook(self, record)
        if self.session.abort is not None:
            self._abort(self.session.abort)

    def _send(self, status: str, trial_index: int, why: str = '') -> None:
        msg = convert.ack(node_name=self.get_name(), trial_index=trial_index, tick=0,
                          status=status, t_s=self._now())
        msg.header.frame_id = why         # aborted: 'escape' or 'close' (ABORT_REASONS)
        self._ack.publish(msg)

    def _abort(self, why: str) -> None:
        """Esc or the close button: tell the runner (StepAck ``aborted``), stop drawing,
        sound and input; standalone (no runner), exit."""
        self.aborted = why
        self._send('aborted', self.session.current, why)
        self.get_logger().warning(f'{ABORT_REASONS[why]}: aborting trial '
                                  f'{self.session.current}')
        self.close()
        if not os.environ.get('DRIVER_SIM_PARENT_PID'):
            raise KeyboardInterrupt       # standalone: stop like Ctrl-C

    def close(self) -> None:
        """Stop input and sound, close the window (ShowBase); idempotent."""
        for c in self._closers:
            c.close()
        if self.engine is not None:
            self.engine.close()
            self.engine = self.view.engine = None


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim driver_display``."""
    run_node(DriverDisplayNode, 'driver_display', args,
             spin=lambda ex, nodes: nodes[0].spin_frame(ex, nodes),
             executor=SingleThreadedExecutor)     # keep-last-1 kept (see run_nodes)
