# SPDX-License-Identifier: Apache-2.0
"""The experiment runner's own rclpy node: trial events out, progress in."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.node import Node

from driver_sim.display.session_io import ABORT_REASONS
from driver_sim.errors import ExperimentError
from driver_sim.experiment.processes import ProcessGroup
from driver_sim.nodes import convert
from driver_sim.nodes.common import publisher, subscription
from driver_sim.topics import RUNNER_NODE
from driver_sim.trial_info import TrialInfo
from driver_sim_msgs.msg import StepAck, VehicleState

__all__ = ['RunnerNode', 'spin_for']


def spin_for(executor: Any, duration_s: float, poll: Callable[[], None] = lambda: None,
             ) -> None:
    """Spin `executor` for `duration_s` of wall time, calling `poll` after each callback
    wait (at most 50 ms apart)."""
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))
        poll()


class RunnerNode(Node):
    """Publish trial events; watch the vehicle and the recorder."""

    def __init__(self, context: Context, *, accelerated: bool,
                 poll: Callable[[], None] = lambda: None) -> None:
        super().__init__(RUNNER_NODE, context=context)
        self._poll = poll     # called after every spin_once (the runner's signal check)
        self._executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self._executor.add_node(self)
        mode = 'accelerated' if accelerated else 'realtime'
        self._pub = publisher(self, 'trial', mode)
        subscription(self, 'vehicle_state_sampled', self._on_state, mode)
        subscription(self, 'step_ack', self._on_ack, mode)
        subscription(self, '/diagnostics', self._on_diagnostics, mode)
        self._vehicle_diag: tuple[float, str, dict[str, str]] | None = None
        self._display_diag: dict[str, Any] = {}
        #: Set (for good) when driver_display reports the subject aborted the session.
        self.aborted = False
        self.abort_reason = ''
        self.reset(-1)

    def reset(self, trial_index: int) -> None:
        """Forget the previous trial's progress."""
        self.trial_index = trial_index
        self.started = self.done = self.closed = False
        self.final_tick = 0
        self.recorder_tick = -1
        self.last_state: VehicleState | None = None
        self._first_stamp_s: float | None = None
        self._progress_wall = time.monotonic()

    def publish_trial(self, event: str, info: TrialInfo) -> None:
        """Latched TrialEvent `event` (start or end) of trial `info`."""
        self._pub.publish(convert.trial_event(info, event=event))

    def _on_state(self, msg: VehicleState) -> None:
        if msg.trial_index != self.trial_index:
            return
        self.started = True
        self.last_state = msg
        self._progress_wall = time.monotonic()
        if self._first_stamp_s is None:
            self._first_stamp_s = convert.seconds(msg.header.stamp)
        if msg.trial_done:
            self.done, self.final_tick = True, int(msg.tick)

    def stalled_s(self) -> float:
        """Wall time since the vehicle's simulated time last advanced (or the reset) [s]."""
        return time.monotonic() - self._progress_wall

    @property
    def sim_time_s(self) -> float | None:
        """The latest vehicle state's time [s], None before the first."""
        return None if self.last_state is None else convert.seconds(self.last_state.header.stamp)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == 'vehicle_dynamics':
                self._vehicle_diag = (time.monotonic(), status.message,
                                      {kv.key: kv.value for kv in status.values})
            elif status.name == 'driver_display':
                level = status.level if isinstance(status.level, int) else ord(status.level)
                self._display_diag = {'level': int(level), 'message': status.message,
                                      **{kv.key: kv.value for kv in status.values}}

    def display_status(self) -> dict[str, Any]:
        """driver_display's latest /diagnostics (``level`` 1: below 50 Hz), {} if none."""
        return dict(self._display_diag)

    def steer_publishers(self) -> list[str]:
        """The nodes publishing ``steer_cmd`` now (one human input: exactly one)."""
        return sorted(i.node_name for i in self.get_publishers_info_by_topic(
            self.resolve_topic_name('steer_cmd')))

    def vehicle_status(self) -> str:
        """vehicle_dynamics' latest /diagnostics message, with its age."""
        if self._vehicle_diag is None:
            return 'nothing on /diagnostics yet'
        wall, text, _ = self._vehicle_diag
        return f'{text!r} ({time.monotonic() - wall:.0f} s ago)'

    def vehicle_waiting(self, silent_s: float = 3.0) -> tuple[tuple[str, ...], str]:
        """Nodes a stalled lock-step waits for, and vehicle_dynamics' text; the vehicle
        itself when its 1 Hz /diagnostics have been silent for `silent_s`."""
        if self._vehicle_diag is None or time.monotonic() - self._vehicle_diag[0] > silent_s:
            return ('vehicle_dynamics',), f'no /diagnostics from it: {self.vehicle_status()}'
        _, text, values = self._vehicle_diag
        nodes = tuple(n for n in values.get('waiting_for_nodes', '').split(',') if n)
        return nodes, text

    @property
    def elapsed_s(self) -> float:
        """Trial time from the first to the latest vehicle state seen [s]."""
        if self.last_state is None or self._first_stamp_s is None:
            return 0.0
        return convert.seconds(self.last_state.header.stamp) - self._first_stamp_s

    def _on_ack(self, msg: StepAck) -> None:
        if msg.node_name == 'driver_display' and msg.status == 'aborted':
            self.aborted = True
            why = ABORT_REASONS.get(msg.header.frame_id, 'the display aborted the session')
            self.abort_reason = f'{why} (trial {msg.trial_index})'
            return
        if msg.node_name != 'recorder' or msg.trial_index != self.trial_index:
            return
        if msg.status == 'step':
            self.recorder_tick = max(self.recorder_tick, int(msg.tick))
        elif msg.status == 'closed':
            self.closed = True

    def spin(self, duration_s: float) -> None:
        """Process callbacks for `duration_s`."""
        spin_for(self._executor, duration_s, self._poll)

    def wait_for(self, condition: Callable[[], bool], group: ProcessGroup, timeout_s: float,
                 what: str) -> None:
        """Spin until `condition`, checking the nodes are alive."""
        end = time.monotonic() + timeout_s
        while not condition():
            group.check()
            if time.monotonic() > end:
                raise ExperimentError(f'timed out after {timeout_s:g} s waiting for {what}')
            self.spin(0.05)
