# SPDX-License-Identifier: Apache-2.0
"""The rclpy node of ``driver-sim watch``: the topics it shows, into a `WatchState`.

Best effort and volatile on every stream (compatible with the reliable writers of an
accelerated run and the best-effort ones of a real-time run), depth 1 on the 500 Hz ones:
the view wants the newest value, and a slow terminal must never hold up a publisher.
"""

from __future__ import annotations

from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from driver_sim.experiment.runner_node import spin_for
from driver_sim.nodes import convert
from driver_sim.nodes.common import LATCHED_QOS, message_class
from driver_sim.online.identifier import Estimate
from driver_sim.online.watch_view import WatchState
from driver_sim.topics import topic

__all__ = ['WatchNode', 'attach']

_NEWEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
_ALL = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


class WatchNode(Node):
    """Subscribe to trial, vehicle_state_sampled, lateral_error and driver_estimate."""

    def __init__(self, context: Context, state: WatchState) -> None:
        super().__init__('driver_sim_watch', context=context)
        self.state = state
        self._executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self._executor.add_node(self)
        self._sub('trial', self._on_trial, LATCHED_QOS)
        self._sub('vehicle_state_sampled', self._on_state, _NEWEST)
        self._sub('lateral_error', self._on_lateral, _NEWEST)
        self._sub('driver_estimate', self._on_estimate, _ALL)

    def _sub(self, name: str, callback: Any, qos: QoSProfile) -> None:
        t = topic(name)
        self.create_subscription(message_class(t.type), t.name, callback, qos)

    def _on_trial(self, msg: Any) -> None:
        self.state.on_trial(convert.trial_from_msg(msg))

    def _on_state(self, msg: Any) -> None:
        self.state.on_state(int(msg.trial_index), convert.seconds(msg.header.stamp),
                            float(msg.speed_mps))

    def _on_lateral(self, msg: Any) -> None:
        if not msg.warmup:
            self.state.on_lateral(float(msg.p95_lateral_error_m), float(msg.buzzer_time_s))

    def _on_estimate(self, msg: Any) -> None:
        self.state.on_estimate(Estimate.from_message(msg))

    def spin(self, duration_s: float) -> None:
        """Process callbacks for `duration_s` of wall time."""
        spin_for(self._executor, duration_s)


def attach(domain_id: int, state: WatchState, show: Any, end: float) -> None:
    """Join `domain_id` (its own rclpy context), feed `state`, let ``show(node, state,
    end)`` spin and draw until the wall time `end` (or Ctrl-C); then leave cleanly."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = WatchNode(context, state)
    try:
        show(node, state, end)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)

