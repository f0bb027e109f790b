# SPDX-License-Identifier: Apache-2.0
"""CAN bridge: the simulator wheel and pedals on a python-can bus (Odhams 2006, 2.1.2).

Topics (relative, sensor-data QoS): pub ``steer_cmd`` (SteerCommand, source HUMAN, with
rate; ``stale`` when wheel frames stop), ``pedals`` (Pedals), ``wheel_state`` (WheelState),
all published from the CAN receive thread as frames arrive (500 Hz) and stamped on
arrival; sub ``torque_demand`` (TorqueDemand, newest only), sent as the torque frame at
``torque_rate_hz`` with torque and slew limits and the column guard; ``/diagnostics``
(frame rates, every error count, bus state, guard trips). Protocol: ``mapping_file`` + its
DBC (docs/can.md). The logic and the threads are in driver_sim.can.bridge.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import can
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from driver_sim.can.bridge import BridgeParams, CanBridge, PedalSample, WheelSample
from driver_sim.can.link import BusConfig
from driver_sim.io.node_schema import RUN_ID
from driver_sim.nodes import convert
from driver_sim.nodes.can_common import (
    declare_bus,
    declare_protocol,
    event_logger,
    pedals_msg,
    wheel_state_msg,
)
from driver_sim.nodes.can_params import BRIDGE
from driver_sim.nodes.common import (
    Diagnostics,
    declare_group,
    declare_param,
    publisher,
    run_node,
    subscription,
)
from driver_sim_msgs.msg import SteerCommand, TorqueDemand


def declare_bridge(node: Node) -> BridgeParams:
    """Declare the bridge's timing and limits (BridgeParams, TorqueLimits fields)."""
    params: BridgeParams = declare_group(node, BRIDGE)
    return params


class CanBridgeNode(Node):
    """Wire a CanBridge to topics; no protocol logic here.

    Parameters
    ----------
    context : Context, optional
        rclpy context (tests run several in one process).
    bus_factory : callable, optional
        Opens the bus instead of ``can.Bus`` (tests inject faults this way).
    bus_defaults : mapping, optional
        Defaults of ``interface`` / ``channel`` (the co-located demo uses virtual).
    parameter_overrides : list of Parameter, optional
        As for rclpy Node.
    """

    def __init__(self, *, context: Context | None = None,
                 bus_factory: Callable[[BusConfig], can.BusABC] | None = None,
                 bus_defaults: Mapping[str, Any] | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__('can_bridge', context=context, parameter_overrides=parameter_overrides)
        declare_param(self, RUN_ID)      # the run it belongs to (it takes no trial events)
        protocol = declare_protocol(self)
        bus = declare_bus(self, bus_defaults)
        params = declare_bridge(self)
        self._pub_steer = publisher(self, 'steer_cmd', 'realtime')     # a human: real time
        self._pub_pedals = publisher(self, 'pedals', 'realtime')
        self._pub_wheel = publisher(self, 'wheel_state', 'realtime')
        self.bridge = CanBridge(protocol, params, bus, on_wheel=self._on_wheel,
                                on_pedals=self._on_pedals, bus_factory=bus_factory,
                                on_event=event_logger(self))
        # only the newest demand counts: a deeper history let a busy executor work through
        # up to 200 stale demands in order (400 ms at 500 Hz), delaying the force-feedback
        # loop beyond its stability margin (the column ran away)
        subscription(self, 'torque_demand', self._on_torque, 'realtime', newest_only=True)
        self.diagnostics = Diagnostics(self, 'can_bridge', self.bridge.diagnostics)
        self.bridge.start()
        self.get_logger().info(f'{bus.interface}:{bus.channel} with {protocol.source}')

    def _on_wheel(self, sample: WheelSample) -> None:   # CAN receive / torque thread
        stamp = self.get_clock().now().to_msg()
        self._pub_steer.publish(convert.steer_command(
            sample.angle_rad, sample.rate_radps, source=SteerCommand.SOURCE_HUMAN,
            stamp_msg=stamp, stale=sample.stale))
        self._pub_wheel.publish(wheel_state_msg(sample, stamp))

    def _on_pedals(self, sample: PedalSample) -> None:
        self._pub_pedals.publish(pedals_msg(sample, self.get_clock().now().to_msg()))

    def _on_torque(self, msg: TorqueDemand) -> None:
        self.bridge.set_torque_demand(msg.column_torque_nm)

    def close(self) -> None:
        """Zero the motor torque and close the bus (run_node calls this on exit)."""
        self.bridge.close()


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim can_bridge``."""
    run_node(CanBridgeNode, 'can_bridge', args)
