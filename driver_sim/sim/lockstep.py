# SPDX-License-Identifier: Apache-2.0
"""Lock-step bookkeeping for accelerated runs: who has acknowledged what."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ['LockStepGate']


class LockStepGate:
    """Track ``ready`` and ``step`` acknowledgements of the nodes the vehicle waits for.

    Acknowledgements are kept per trial, so one that arrives before the vehicle has heard
    of its trial (the nodes race each other at a trial start) still counts.

    Parameters
    ----------
    ready_nodes : iterable of str
        Nodes that must report ``ready`` before a trial starts (e.g. ``virtual_driver``,
        ``lateral_error_monitor``, ``recorder``).
    step_nodes : iterable of str
        Nodes whose ``step`` acknowledgements bound how far the vehicle may run ahead
        (``lateral_error_monitor``, ``recorder``).
    """

    def __init__(self, ready_nodes: Iterable[str], step_nodes: Iterable[str] = ()) -> None:
        self.ready_nodes = tuple(n for n in ready_nodes if n)
        self.step_nodes = tuple(n for n in step_nodes if n)
        self.trial_index = -1
        self._ready: dict[int, set[str]] = {}
        self._ticks: dict[int, dict[str, int]] = {}

    def reset(self, trial_index: int) -> None:
        """From now on, wait for the nodes of `trial_index`."""
        self.trial_index = int(trial_index)
        for old in [k for k in self._ready if k < self.trial_index]:
            del self._ready[old]
        for old in [k for k in self._ticks if k < self.trial_index]:
            del self._ticks[old]

    def on_ack(self, node: str, trial_index: int, tick: int, status: str) -> None:
        """Record one StepAck (unknown nodes are ignored)."""
        if status == 'ready' and node in self.ready_nodes:
            self._ready.setdefault(trial_index, set()).add(node)
        elif status == 'step' and node in self.step_nodes:
            ticks = self._ticks.setdefault(trial_index, {})
            ticks[node] = max(ticks.get(node, -1), int(tick))

    def all_ready(self) -> bool:
        """Every ready node is ready for the current trial."""
        return self._ready.get(self.trial_index, set()).issuperset(self.ready_nodes)

    def missing(self) -> tuple[str, ...]:
        """Nodes not yet ready (for diagnostics)."""
        have = self._ready.get(self.trial_index, set())
        return tuple(n for n in self.ready_nodes if n not in have)

    def lagging(self, tick: int) -> tuple[str, ...]:
        """Step nodes that have not acknowledged `tick` of the current trial yet."""
        ticks = self._ticks.get(self.trial_index, {})
        return tuple(n for n in self.step_nodes if ticks.get(n, -1) < tick)

    def acked_through(self, tick: int) -> bool:
        """Every step node has processed everything up to `tick` in the current trial."""
        ticks = self._ticks.get(self.trial_index, {})
        return all(ticks.get(n, -1) >= tick for n in self.step_nodes)
