# SPDX-License-Identifier: Apache-2.0
"""An extra DDS participant, as RViz, Foxglove or ``ros2 topic echo`` would be.

``python extra_participant.py`` (ROS_DOMAIN_ID etc. from the environment) subscribes to
every topic of the table, alternately reliable and best effort (volatile, depth 10, as
those tools do), prints ``up`` once its subscriptions exist, spins until SIGINT or SIGTERM
and then prints one JSON line: messages received per topic.
"""

from __future__ import annotations

import json
import os
import signal
import threading

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from driver_sim.nodes.common import message_class
from driver_sim.topics import TOPICS


def subscribe_to_everything(node: Node) -> dict[str, int]:
    """Subscribe `node` to every topic of the table; returns the growing counts."""
    counts = dict.fromkeys(TOPICS, 0)
    for i, t in enumerate(TOPICS.values()):
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE if i % 2
                         else ReliabilityPolicy.BEST_EFFORT)

        def count(_raw: bytes, name: str = t.name) -> None:
            counts[name] += 1
        node.create_subscription(message_class(t.type), t.name, count, qos, raw=True)
    return counts


def main() -> None:
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = Node(f'extra_participant_{os.getpid()}')
    counts = subscribe_to_everything(node)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    print('up', flush=True)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
    print(json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
