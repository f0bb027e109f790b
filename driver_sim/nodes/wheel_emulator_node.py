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
from driver_sim.can.emulator import HAND_MODES, ColumnParams, HandParams, WheelEmulator
from driver_sim.can.link import BusConfig
from driver_sim.nodes.can_common import declare_bus, declare_protocol, event_logger
from driver_sim.nodes.common import Diagnostics, declare, run_node, subscription
from driver_sim_msgs.msg import Pedals, SteerCommand


def declare_emulator(node: Node) -> WheelEmulator:
    """Declare the column and hand parameters; build the emulator."""
    column = ColumnParams(
        inertia_kgm2=declare(node, 'column_inertia_kgm2', 0.04, 'J [kg m^2] (vehicle.yaml)',
                             low=1e-4, high=10.0),
        damping_nms_per_rad=declare(node, 'device_damping_nms_per_rad', 0.0,
                                    'device viscous friction b [N m s/rad]', low=0.0,
                                    high=100.0),
        stiffness_nm_per_rad=declare(node, 'device_stiffness_nm_per_rad', 0.0,
                                     'mechanical centring spring k [N m/rad]', low=0.0,
                                     high=1000.0),
        friction_nm=declare(node, 'device_friction_nm', 0.0, 'Coulomb friction [N m]',
                            low=0.0, high=100.0),
        max_angle_rad=declare(node, 'max_angle_rad', 7.853981633974483, 'end stops [rad]',
                              low=0.1, high=50.0))
    hand = HandParams(
        mode=declare(node, 'hand_mode', 'none', ' | '.join(HAND_MODES)),
        stiffness_nm_per_rad=declare(node, 'hand_stiffness_nm_per_rad', 60.0, 'K_p [N m/rad]',
                                     low=0.0, high=1e4),
        damping_nms_per_rad=declare(node, 'hand_damping_nms_per_rad', 2.0,
                                    'K_d [N m s/rad]', low=0.0, high=1e3),
        integral_nm_per_rads=declare(node, 'hand_integral_nm_per_rads', 100.0,
                                     'K_i [N m/(rad s)]', low=0.0, high=1e5),
        max_torque_nm=declare(node, 'hand_max_torque_nm', 20.0, '|T_hand| [N m]', low=0.01,
                              high=1000.0),
        profile=declare(node, 'hand_profile', 'step', 'step | sine (torque, angle modes)'),
        amplitude=declare(node, 'hand_amplitude', 0.0, '[N m] (torque) or [rad] (angle)',
                          low=-100.0, high=100.0),
        frequency_hz=declare(node, 'hand_frequency_hz', 0.5, 'sine frequency [Hz]', low=0.0,
                             high=100.0),
        start_s=declare(node, 'hand_start_s', 0.0, 'profile start, device time [s]', low=0.0,
                        high=1e6))
    return WheelEmulator(column, hand)


def declare_device(node: Node) -> DeviceParams:
    """Declare the device's timing and fixed pedal positions."""
    return DeviceParams(
        rate_hz=declare(node, 'rate_hz', 500.0, 'frame rate [Hz]', low=1.0, high=10000.0),
        torque_timeout_s=declare(node, 'torque_timeout_s', 0.02,
                                 'motor off without torque frames for [s]', low=0.001,
                                 high=10.0),
        heartbeat_period_s=declare(node, 'heartbeat_period_s', 0.0,
                                   'status frame period [s]; 0: the DBC cycle time', low=0.0,
                                   high=60.0),
        throttle_ratio=declare(node, 'throttle_ratio', 0.0, 'throttle sent [0-1]', low=0.0,
                               high=1.0),
        brake_ratio=declare(node, 'brake_ratio', 0.0, 'brake sent [0-1]', low=0.0, high=1.0))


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
