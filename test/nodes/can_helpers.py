# SPDX-License-Identifier: Apache-2.0
"""Helpers of the CAN node tests: in-process CAN nodes on the probe's context, a scripted
device on a real python-can virtual bus, and /diagnostics look-ups."""

from __future__ import annotations

import math
import threading
import time
import uuid
from collections.abc import Callable
from typing import Any

import can
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import PARAMS, Probe

from driver_sim.can.link import BusConfig
from driver_sim.can.protocol import CanProtocol, load_protocol
from driver_sim.core.road_generators import straight_road
from driver_sim.nodes import convert
from driver_sim.nodes.can_bridge_node import CanBridgeNode
from driver_sim.nodes.common import LATCHED_QOS
from driver_sim.nodes.wheel_emulator_node import WheelEmulatorNode
from driver_sim_msgs.msg import Road

MAPPING = PARAMS / 'can' / 'sim_wheel.yaml'


def new_channel() -> str:
    """A virtual CAN channel no other test uses."""
    return f'test-{uuid.uuid4().hex[:10]}'


def protocol() -> CanProtocol:
    return load_protocol(MAPPING)


def add_node(probe: Probe, cls: type[Node], channel: str, *,
             bus_factory: Callable[[BusConfig], can.BusABC] | None = None,
             **params: Any) -> Any:
    """Build a CAN node in the probe's context, spun by its own executor thread (as in
    its own process), so it runs whether or not the test is spinning the probe."""
    overrides = [Parameter(k, value=v) for k, v in
                 {'interface': 'virtual', 'channel': channel, 'mapping_file': str(MAPPING),
                  **params}.items()]
    node = cls(context=probe.context, bus_factory=bus_factory, parameter_overrides=overrides)
    executor = SingleThreadedExecutor(context=probe.context)
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set() and probe.context.ok():
            executor.spin_once(timeout_sec=0.05)
    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    node._test_spin = (executor, stop, thread)
    return node


def remove_node(probe: Probe, node: Any) -> None:
    """Stop its thread, close it (the bridge zeroes the torque), destroy it."""
    executor, stop, thread = node._test_spin
    stop.set()
    thread.join(5.0)
    node.close()
    executor.remove_node(node)
    executor.shutdown()
    node.destroy_node()


def bridge(probe: Probe, channel: str, **kw: Any) -> CanBridgeNode:
    return add_node(probe, CanBridgeNode, channel, **kw)


def emulator(probe: Probe, channel: str, **kw: Any) -> WheelEmulatorNode:
    return add_node(probe, WheelEmulatorNode, channel, **kw)


def publish_road(probe: Probe, length_m: float = 3000.0) -> None:
    """A latched straight road: the vehicle starts its trial (auto_start)."""
    pub = probe.node.create_publisher(Road, 'road', LATCHED_QOS)
    pub.publish(convert.road_msg(straight_road(length_m, 3.5), trial_index=0,
                                 vehicle_width_m=2.0, t_s=0.0))


def diag(diags: list[DiagnosticArray], name: str) -> tuple[int, str, dict[str, str]] | None:
    """(level, message, values) of the latest status called `name`, or None."""
    for arr in reversed(diags):
        for s in arr.status:
            if s.name == name:
                return s.level[0], s.message, {kv.key: kv.value for kv in s.values}
    return None


def diag_value(diags: list[DiagnosticArray], name: str, key: str) -> float:
    got = diag(diags, name)
    if got is None or key not in got[2]:
        return float('nan')
    v = got[2][key]
    return float(v == 'True') if v in ('True', 'False') else float(v)


class ScriptedDevice:
    """The test's wheel device: frames from a thread (500 Hz) on a real virtual bus.

    The thread *paces* the frames (it sleeps to the next period); `start` with ``count``
    sends that many and stops (`sending` turns False).
    """

    def __init__(self, channel: str, proto: CanProtocol) -> None:
        self.proto = proto
        self.bus = can.Bus(interface='virtual', channel=channel)
        self.sent: list[float] = []
        self.counter = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        # exact on the wire (0.001 deg resolution): every frame's angle is recognisable
        self.angle: Callable[[int], float] = lambda k: math.radians(0.01 * (k % 1000))

    def send(self, group: str, values: dict[str, float], counter: int | None = None) -> None:
        c = self.counter if counter is None else counter
        self.bus.send(self.proto.encode(group, values, counter=c))

    def start(self, *, period_s: float = 0.002, count: int | None = None) -> None:
        self._stop.clear()
        end = None if count is None else self.counter + count

        def run() -> None:
            due = time.monotonic()
            while not self._stop.is_set() and (end is None or self.counter < end):
                a = self.angle(self.counter)
                self.send('wheel', {'angle': a, 'rate': 0.25, 'motor_torque': 0.0})
                self.send('pedals', {'throttle': 0.3, 'brake': 0.1})
                if self.counter % 50 == 0:
                    self.send('status', {'status': 0.0, 'enabled': 1.0},
                              counter=self.counter // 50)
                self.sent.append(a)
                self.counter += 1
                due += period_s
                time.sleep(max(due - time.monotonic(), 0.0))       # paces the sender
        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()

    @property
    def sending(self) -> bool:
        """The sender thread is running."""
        return self._thread is not None and self._thread.is_alive()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    def torque_frames(self, duration_s: float) -> list[dict[str, float]]:
        """Decoded torque frames received for `duration_s` (with their bus timestamps)."""
        out, end = [], time.monotonic() + duration_s
        while time.monotonic() < end:
            msg = self.bus.recv(0.01)
            if msg is not None and msg.arbitration_id == self.proto.frame_id('torque'):
                d = self.proto.decode(msg.arbitration_id, msg.data)
                out.append({'t': msg.timestamp, 'counter': d.counter, **d.values})
        return out

    def drain(self) -> None:
        while self.bus.recv(0.0) is not None:
            pass

    def close(self) -> None:
        self.stop()
        self.bus.shutdown()
