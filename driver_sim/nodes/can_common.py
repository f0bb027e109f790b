# SPDX-License-Identifier: Apache-2.0
"""What the CAN nodes share: bus and protocol parameters, and samples -> messages.

The parameters are those of `driver_sim.io.param_schema` (BUS, PROTOCOL), read off
`driver_sim.can.link.BusConfig`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.node import Node

from driver_sim.can.bridge import PedalSample, WheelSample
from driver_sim.can.link import BusConfig
from driver_sim.can.protocol import CanProtocol, load_protocol
from driver_sim.nodes.can_params import BUS, PROTOCOL
from driver_sim.nodes.common import declare_group
from driver_sim_msgs.msg import Pedals, WheelState

__all__ = ['declare_bus', 'declare_protocol', 'event_logger', 'pedals_msg', 'wheel_state_msg']

def declare_protocol(node: Node) -> CanProtocol:
    """Declare ``mapping_file`` and load it with its DBC (ConfigError at start-up if bad)."""
    path: str = declare_group(node, PROTOCOL)
    return load_protocol(path or None)


def declare_bus(node: Node, defaults: Mapping[str, Any] | None = None) -> BusConfig:
    """Declare the bus parameters (BusConfig's fields, ``bus_kwargs`` as JSON).

    Parameters
    ----------
    node : Node
        The node declaring them.
    defaults : mapping, optional
        Other defaults of ``interface`` and ``channel`` (the co-located demo: virtual).

    Returns
    -------
    BusConfig
        Validated.
    """
    bus: BusConfig = declare_group(node, BUS, defaults=defaults)
    return bus


def event_logger(node: Node) -> Callable[[str], None]:
    """A fault line -> the node's log, throttled (the counts are on /diagnostics)."""
    logger = node.get_logger()

    def say(text: str) -> None:
        logger.warning(text, throttle_duration_sec=1.0)
    return say


def wheel_state_msg(sample: WheelSample, stamp: Time) -> WheelState:
    """WheelState of a bridge sample."""
    msg = WheelState()
    msg.header.stamp = stamp
    msg.steer_wheel_angle_rad = float(sample.angle_rad)
    msg.steer_wheel_rate_radps = float(sample.rate_radps)
    msg.motor_torque_nm = float(sample.motor_torque_nm)
    msg.counter = int(sample.counter) % 256
    msg.status = int(sample.status) % 256
    msg.stale = bool(sample.stale)
    return msg


def pedals_msg(sample: PedalSample, stamp: Time) -> Pedals:
    """Pedals of a bridge sample."""
    msg = Pedals()
    msg.header.stamp = stamp
    msg.throttle_ratio = float(sample.throttle_ratio)
    msg.brake_ratio = float(sample.brake_ratio)
    msg.stale = bool(sample.stale)
    return msg
