# SPDX-License-Identifier: Apache-2.0
"""Hold a node's ``ready`` until its streams are matched (every run of the runner).

The streams are volatile (reliable in lock-step, best effort in real time): a message
published before its reader has matched the writer is lost to that reader, and the
lock-step then waits for ever, or a bag lacks the first seconds of a topic (in real time
the human's ``steer_cmd``). So in a run (parameter ``lockstep_graph``: the run's node
names, set by the experiment runner) a node acknowledges ``ready`` only once every stream
the topic table says it shares with another node of the run is matched on its side
(`topics.matched_streams`, `sim.trial_readiness.unmatched_streams`), and the
vehicle starts only once its own publishers are matched too. Both ends of every pair
check, each by the rmw's matched count (``Publisher.get_subscription_count``,
``Subscription.get_publisher_count``, the DDS reader/writer match on rclpy 7.1.6), and
the count must cover every compatible endpoint the graph lists as well, so an extra
participant subscribed to everything cannot stand in for a real consumer.

Matching is checked once: the endpoints are made in each node's ``__init__`` and live as
long as the node, so once matched they stay matched.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock as WallClock
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from driver_sim.io.node_schema import LOCKSTEP_GRAPH
from driver_sim.nodes.common import declare_param
from driver_sim.sim.trial_readiness import EndpointView, unmatched_streams
from driver_sim.topics import TOPICS, matched_streams

__all__ = ['StreamMatching']

#: How often unmatched streams are looked at again [s, wall time].
_POLL_S = 0.02
#: After this long unmatched, say which streams (then every as long again) [s].
_REPORT_S = 10.0


class StreamMatching:
    """Run actions (a ``ready`` acknowledgement) only once `node`'s streams are matched.

    Declares the parameter ``lockstep_graph`` (comma-separated node names of the run;
    empty, the default: standalone, nothing to wait for).

    Parameters
    ----------
    node : Node
        The node, its publishers and subscriptions already created.
    """

    def __init__(self, node: Node) -> None:
        graph = declare_param(node, LOCKSTEP_GRAPH)
        self._node = node
        self._needs = matched_streams(node.get_name(),
                                      [n.strip() for n in str(graph).split(',') if n.strip()])
        self.matched = not self._needs
        self._actions: list[Callable[[], None]] = []
        self._waited_s = 0.0
        self._timer: Any = None
        if not self.matched:
            self._timer = node.create_timer(_POLL_S, self._poll, clock=WallClock())

    def when_matched(self, action: Callable[[], None]) -> None:
        """Run `action` now if matched, else as soon as the streams are (in order)."""
        if self.matched:
            action()
        else:
            self._actions.append(action)

    def unmatched(self) -> tuple[str, ...]:
        """The streams not matched yet, each with what is missing (empty once matched)."""
        if self.matched:
            return ()
        node = self._node
        readers = {}
        for sub in node.subscriptions:
            name = _relative(sub.topic_name)
            if name in self._needs.readers:
                infos = node.get_publishers_info_by_topic(sub.topic_name)
                readers[name] = EndpointView(sub.get_publisher_count(), _compatible(
                    infos, sub.qos_profile, ours_publishes=False))
        writers = {}
        for pub in node.publishers:
            name = _relative(pub.topic_name)
            if name in self._needs.writers:
                infos = node.get_subscriptions_info_by_topic(pub.topic_name)
                writers[name] = EndpointView(pub.get_subscription_count(), _compatible(
                    infos, pub.qos_profile, ours_publishes=True))
        return unmatched_streams(self._needs, readers, writers)

    def _poll(self) -> None:
        missing = self.unmatched()
        if missing:
            self._waited_s += _POLL_S
            if self._waited_s >= _REPORT_S:
                self._waited_s = 0.0
                self._node.get_logger().warning('waiting for matched streams: '
                                                + '; '.join(missing))
            return
        self.matched = True
        self._timer.cancel()
        self._node.destroy_timer(self._timer)
        actions, self._actions = self._actions, []
        for action in actions:
            action()


def _relative(name: str) -> str:
    """A resolved topic name as the table names it (the run's nodes have no namespace)."""
    return name[1:] if name[1:] in TOPICS else name


def _compatible(infos: list[Any], ours: Any, *, ours_publishes: bool) -> tuple[str, ...]:
    """Node names of the endpoints in `infos` whose QoS can match `ours` (the QoS of our
    publisher if `ours_publishes`, else of our subscription).

    Only reliability and durability decide: the graph reports a remote endpoint's unset
    deadline and liveliness lease as infinite, which ``qos_check_compatible`` then takes
    for a requested deadline the local default does not offer (rclpy 7.1.6).
    """
    out = []
    for info in infos:
        pub_qos, sub_qos = (ours, info.qos_profile) if ours_publishes else (info.qos_profile,
                                                                            ours)
        best_effort_to_reliable = (pub_qos.reliability == ReliabilityPolicy.BEST_EFFORT
                                   and sub_qos.reliability == ReliabilityPolicy.RELIABLE)
        volatile_to_latched = (pub_qos.durability == DurabilityPolicy.VOLATILE
                               and sub_qos.durability == DurabilityPolicy.TRANSIENT_LOCAL)
        if not (best_effort_to_reliable or volatile_to_latched):
            out.append(info.node_name)
    return tuple(out)
