# SPDX-License-Identifier: Apache-2.0
"""When a node that needs both a trial's road and its start event is ready for it.

The runner publishes a trial's start event on ``trial`` and road_server answers it with the
road on ``road``: two topics, two writers, so a subscriber may see them in either order. The
vehicle starts a trial when every ready node has acknowledged it, so a node acknowledging on
the road alone can get the trial's first states before its start event; the monitor then
scored the warm-up (``warmup_s``) and flagged it as not warm-up (seen once in a fresh-clone
CI run of the bit-identical replay test). A node keeps one `TrialReadiness` and acknowledges
when it says the trial is complete.
"""

from __future__ import annotations

from driver_sim.trial_info import TrialInfo

__all__ = ['TrialReadiness']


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
