# SPDX-License-Identifier: Apache-2.0
"""What the screen shows between trials: "next trial" with a countdown, "session complete".

A pure state machine over trial events, vehicle states and the time: `SessionScreens`
answers, for each frame, either None (drive: the road) or the text to show.
"""

from __future__ import annotations

import math

from driver_sim.trial_info import TrialInfo

__all__ = ['SessionScreens']


class SessionScreens:
    """Screen text per frame.

    Before the first trial: "waiting". After a trial's start event and before its first
    vehicle state: "Trial n", counting down to the event's ``start_time_s`` if that lies
    ahead, else "get ready". While states of the started trial arrive: None (the road).
    After a trial's end event: "session complete" when it was the last of
    ``trial_count`` (when known), else "next trial" counting down ``countdown_s``.

    Parameters
    ----------
    countdown_s : float
        Pause counted down after a trial's end [s].
    """

    def __init__(self, countdown_s: float) -> None:
        self.countdown_s = countdown_s
        self.trial: int | None = None
        self.trial_count = 0
        self.start_s = 0.0
        self.ended_at: float | None = None
        self.driving = False
        self.complete = False

    def on_start(self, info: TrialInfo) -> None:
        """A trial's start event."""
        self.trial, self.start_s = info.trial_index, info.start_time_s
        self.trial_count = info.trial_count
        self.ended_at, self.driving, self.complete = None, False, False

    def on_end(self, info: TrialInfo, now_s: float) -> None:
        """A trial's end event at `now_s`."""
        self.driving = False
        self.ended_at = now_s
        count = info.trial_count or self.trial_count
        self.complete = count > 0 and info.trial_index >= count - 1

    def on_state(self, trial_index: int, trial_done: bool) -> None:
        """A vehicle state of `trial_index` (``trial_done``: its last)."""
        if trial_index == self.trial and self.ended_at is None:
            self.driving = not trial_done

    def text(self, now_s: float) -> str | None:
        """The screen's text at `now_s`, or None to show the road."""
        if self.complete:
            return 'Session complete\n\nThank you'
        if self.driving:
            return None
        if self.ended_at is not None:
            left = self.countdown_s - (now_s - self.ended_at)
            nxt = (self.trial or 0) + 2
            if left > 0.0:
                return f'Next trial: {nxt}\n\n{math.ceil(left)}'
            return f'Next trial: {nxt}\n\nget ready'
        if self.trial is None:
            return 'Waiting for the first trial'
        left = self.start_s - now_s
        if left > 0.0:
            return f'Trial {self.trial + 1}\n\n{math.ceil(left)}'
        return f'Trial {self.trial + 1}\n\nget ready'
