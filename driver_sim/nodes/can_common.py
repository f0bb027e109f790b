# SPDX-License-Identifier: Apache-2.0
"""What the CAN nodes share: bus and protocol parameters, and samples -> messages."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.node import Node

from driver_sim.can.bridge import PedalSample, WheelSample
from driver_sim.can.link import BusConfig
from driver_sim.can.protocol import CanProtocol, load_protocol
from driver_sim.errors import ConfigError
from driver_sim.nodes.common import declare
from driver_sim_msgs.msg import Pedals, WheelState

__all__ = ['declare_bus', 'declare_protocol', 'event_logger', 'pedals_msg', 'wheel_state_msg']

BUS_DEFAULTS: dict[str, Any] = {'interface': 'socketcan', 'channel': 'can0'}


def declare_protocol(node: Node) -> CanProtocol:
    """Declare ``mapping_file`` and load it with its DBC (ConfigError at start-up if bad)."""
    path = declare(node, 'mapping_file', '',
                   'CAN mapping YAML (names the DBC); empty: params/can/sim_wheel.yaml')
    return load_protocol(path or None)


def declare_bus(node: Node, defaults: Mapping[str, Any] | None = None) -> BusConfig:
    """Declare the bus parameters and return them as a BusConfig.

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
    d = {**BUS_DEFAULTS, **(defaults or {})}
    interface = declare(node, 'interface', d['interface'],
                        'python-can interface: socketcan, pcan, kvaser, vector, virtual, '
                        'udp_multicast, ...')
    channel = declare(node, 'channel', d['channel'], 'interface channel (can0, PCAN_USBBUS1, '
                      '239.74.163.2, ...)')
    bitrate = declare(node, 'bitrate', 500000, 'bit rate [bit/s]; 0: the interface default',
                      low=0, high=8000000)
    raw = declare(node, 'bus_kwargs', '{}', 'extra interface keyword arguments, JSON object')
    try:
        kwargs = json.loads(raw)
    except json.JSONDecodeError as err:
        raise ConfigError(f'parameter bus_kwargs must be a JSON object, got {raw!r}: {err}; '
                          'e.g. \'{"fd": false}\'') from err
    if not isinstance(kwargs, dict):
        raise ConfigError(f'parameter bus_kwargs must be a JSON object, got {raw!r}')
    return BusConfig(
        interface=interface, channel=channel, bitrate=bitrate, kwargs=kwargs,
        receive_timeout_s=declare(node, 'receive_timeout_s', 0.05, 'longest recv block [s]',
                                  low=0.001, high=1.0),
        send_timeout_s=declare(node, 'send_timeout_s', 0.0005, 'send timeout [s]',
                               low=0.0, high=0.1),
        send_retries=declare(node, 'send_retries', 3, 'retries of a failed send',
                             low=0, high=100),
        send_backoff_s=declare(node, 'send_backoff_s', 0.0001,
                               'first retry back-off [s], doubling', low=0.0, high=0.1),
        reopen_after_errors=declare(node, 'reopen_after_errors', 3,
                                    'receive errors in a row that reopen the bus', low=1,
                                    high=1000),
        reopen_backoff_s=declare(node, 'reopen_backoff_s', 0.05,
                                 'first reopen back-off [s], doubling', low=0.0, high=60.0),
        reopen_backoff_max_s=declare(node, 'reopen_backoff_max_s', 2.0,
                                     'longest reopen back-off [s]', low=0.0, high=600.0))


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
