# SPDX-License-Identifier: Apache-2.0
"""Wheel emulator: a python-can device that behaves like the rig's steering wheel.

It receives torque frames, integrates ``J delta'' = T_motor + T_hand (- friction)`` and sends
wheel-state, pedal and heartbeat frames at ``rate_hz`` (driver_sim.can.device). The hand
is scripted (``hand_mode`` torque / angle) or tracks ``hand_target`` (SteerCommand, e.g. a
virtual driver's ``steer_cmd`` remapped: ``-r steer_cmd:=hand_target``). Topics (relative):
sub ``hand_target`` (SteerCommand), ``pedal_target`` (Pedals); pub ``/diagnostics``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import can
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from driver_sim.can.device import DeviceParams, WheelDevice
from driver_sim.can.emulator import WheelEmulator
from driver_sim.can.link import BusConfig
from driver_sim.io.node_schema import RUN_ID
from driver_sim.nodes.can_common import declare_bus, declare_protocol, event_logger
from driver_sim.nodes.can_params import DEVICE, EMULATOR
from driver_sim.nodes.common import (
    Diagnostics,
    declare_group,
    declare_param,
    run_node,
    subscription,
)
from driver_sim_msgs.msg import Pedals, SteerCommand


def declare_emulator(node: Node) -> WheelEmulator:
    """Declare the column and hand parameters (ColumnParams, ``hand_*`` HandParams)."""
    emulator: WheelEmulator = declare_group(node, EMULATOR)
    return emulator


def declare_device(node: Node) -> DeviceParams:
    """Declare the device's timing and fixed pedal positions (DeviceParams fields)."""
    device: DeviceParams = declare_group(node, DEVICE)
    return device


class WheelEmulatorNode(Node):
    """Wire a WheelDevice to its hand and pedal targets.

    Parameters
    ----------
    context : Context, optional
        rclpy context.
    bus_factory : callable, optional
        Opens the bus instead of ``can.Bus``.
    bus_defaults : mapping, optional
        Defaults of ``interface`` / ``channel``.
    parameter_overrides : list of Parameter, optional
        As for rclpy Node.
    """

    def __init__(self, *, context: Context | None = None,
                 bus_factory: Callable[[BusConfig], can.BusABC] | None = None,
                 bus_defaults: Mapping[str, Any] | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__('wheel_emulator', context=context,
                         parameter_overrides=parameter_overrides)
        declare_param(self, RUN_ID)      # the run it belongs to (it takes no trial events)
        protocol = declare_protocol(self)
        bus = declare_bus(self, bus_defaults)
        emulator = declare_emulator(self)
        self.device = WheelDevice(protocol, emulator, declare_device(self), bus,
                                  bus_factory=bus_factory, on_event=event_logger(self))
        subscription(self, 'hand_target', self._on_hand, 'realtime')   # the rig: real time
        subscription(self, 'pedal_target', self._on_pedals, 'realtime')
        Diagnostics(self, 'wheel_emulator', lambda: (
            0 if self.device.link.is_open else 2, f'hand {emulator.hand.mode}',
            self.device.stats()))
        self.device.start()

    def _on_hand(self, msg: SteerCommand) -> None:
        self.device.set_hand_target(msg.steer_wheel_angle_rad, msg.steer_wheel_rate_radps)

    def _on_pedals(self, msg: Pedals) -> None:
        self.device.set_pedals(msg.throttle_ratio, msg.brake_ratio)

    def close(self) -> None:
        """Stop the device (run_node calls this on exit)."""
        self.device.close()


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim wheel_emulator``."""
    run_node(WheelEmulatorNode, 'wheel_emulator', args)
