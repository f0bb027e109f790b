# SPDX-License-Identifier: Apache-2.0
"""When a node that needs both a trial's road and its start event is ready for it.

The runner publishes a trial's start event on ``trial`` and road_server answers it with the
road on ``road``: two topics, two writers, so a subscriber may see them in either order. The
vehicle starts a trial when every ready node has acknowledged it, so a node acknowledging on
the road alone can get the trial's first states before its start event; the monitor then
scored the warm-up (``warmup_s``) and flagged it as not warm-up (seen once in a fresh-clone
CI run of the bit-identical replay test). A node keeps one `TrialReadiness` and acknowledges
when it says the trial is complete.

"Ready" also means the node's lock-step streams are matched (`unmatched_streams`): the
streams are reliable but volatile, so a message published before its reader has matched
the writer is lost, and the lock-step then waits for ever, or a bag lacks its first
seconds. Which streams each node needs is the topic table's (`topics.matched_streams`).
"""

from __future__ import annotations

from dataclasses import dataclass

from driver_sim.topics import StreamNeeds
from driver_sim.trial_info import TrialInfo

__all__ = ['EndpointView', 'TrialReadiness', 'unmatched_streams']


class TrialReadiness:
    """Collect, per trial index, the road and the start event; complete when both are in.

    Only the newest trial is kept: a road or start event of another trial replaces it.

    Attributes
    ----------
    index : int
        The trial being collected (-1 before any).
    start : TrialInfo or None
        The start event (``convert.trial_from_msg``) of `index`, if in.
    """

    def __init__(self) -> None:
        self.index = -1
        self.start: TrialInfo | None = None
        self._road = False
        self._announced = False

    def _select(self, index: int) -> None:
        if index != self.index:
            self.index, self.start, self._road, self._announced = index, None, False, False

    def on_start(self, info: TrialInfo) -> bool:
        """The start event of trial ``info.trial_index``; True when this completes it (once
        per trial)."""
        self._select(info.trial_index)
        self.start = info
        return self._announce_once()

    def on_road(self, index: int) -> bool:
        """The road of trial `index`; True when this completes it (once per trial)."""
        self._select(index)
        self._road = True
        return self._announce_once()

    @property
    def complete(self) -> bool:
        """Both the road and the start event of `index` are in."""
        return self._road and self.start is not None

    def _announce_once(self) -> bool:
        if self.complete and not self._announced:
            self._announced = True
            return True
        return False

    def info(self, index: int) -> TrialInfo | None:
        """Trial `index`'s start event, or None if it is not in (standalone use: a vehicle
        started by a road alone has no start event)."""
        if index != self.index:
            return None
        return self.start


@dataclass(frozen=True, slots=True)
class EndpointView:
    """What a node sees of the other side of one of its publishers or subscriptions.

    Attributes
    ----------
    matched : int
        The rmw's matched count (``Publisher.get_subscription_count``,
        ``Subscription.get_publisher_count``): remote endpoints this one is really paired with.
    graph_nodes : tuple of str
        Node names of the QoS-compatible endpoints on the other side that the ROS graph
        lists (one entry per endpoint, so extra participants count too).
    """

    matched: int
    graph_nodes: tuple[str, ...]


def unmatched_streams(needs: StreamNeeds, readers: dict[str, EndpointView],
                      writers: dict[str, EndpointView]) -> tuple[str, ...]:
    """The streams of `needs` not yet matched (for diagnostics; empty: all are).

    A stream is matched when the graph lists every node the table expects on the other
    side and the matched count covers every compatible endpoint the graph lists, at least
    the expected ones. Counting the graph's endpoints too is what keeps an extra
    participant (``ros2 topic echo``, RViz, a recorder of every topic) from standing in
    for a real consumer that is still unmatched: the count must reach the expected nodes
    *and* the extras. Of alternative publishers (``needs.any_of``, the steering source)
    one listed suffices. `readers` and `writers` map topic names of ``needs.readers`` and
    ``needs.writers`` to what the node sees; a missing topic is unmatched.
    """
    out = []
    for kind, want, seen in (('from', needs.readers, readers), ('to', needs.writers, writers)):
        for name, nodes in want.items():
            view = seen.get(name)
            if view is None:
                out.append(f'{name} {kind} {", ".join(nodes)} (no endpoint)')
                continue
            absent = [n for n in nodes if n not in view.graph_nodes]
            expected = len(nodes)
            if name in needs.any_of and kind == 'from':    # alternatives: one suffices
                absent = absent if len(absent) == len(nodes) else []
                expected = 1
            need = max(expected, len(view.graph_nodes))
            if absent or view.matched < need:
                who = f'{", ".join(absent)} not discovered' if absent else \
                    f'{view.matched} of {need} matched'
                out.append(f'{name} {kind} {", ".join(nodes)} ({who})')
    return tuple(out)
