# SPDX-License-Identifier: Apache-2.0
"""Running per-trial path-error statistics: 95th percentiles and time out of lane."""

from __future__ import annotations

import numpy as np

__all__ = ['TrialStats']


class TrialStats:
    """Accumulate |e_y| and |heading error| after the warm-up (section 5.4.1's rho_95).

    Samples are kept (a 4 km trial at 500 Hz is ~100k floats); percentiles are recomputed
    at most every `refresh` samples so a 500 Hz caller pays O(1) on most calls.

    Parameters
    ----------
    percentile : float
        Which percentile (95).
    refresh : int
        Recompute the percentiles after this many new samples.
    """

    def __init__(self, percentile: float = 95.0, refresh: int = 50) -> None:
        self.percentile, self.refresh = float(percentile), int(refresh)
        self.reset()

    def reset(self) -> None:
        """Forget everything (new trial)."""
        self._e: list[float] = []
        self._h: list[float] = []
        self.buzzer_time_s = 0.0
        self._since = 0
        self.p_lateral_error_m = 0.0
        self.p_heading_error_rad = 0.0

    def add(self, lateral_error_m: float, heading_error_rad: float, out_of_lane: bool,
            dt_s: float) -> None:
        """One sample after the warm-up, held for `dt_s`."""
        self._e.append(abs(lateral_error_m))
        self._h.append(abs(heading_error_rad))
        if out_of_lane:
            self.buzzer_time_s += dt_s
        self._since += 1
        if self._since >= self.refresh or len(self._e) < self.refresh:
            self._since = 0
            self.p_lateral_error_m = float(np.percentile(self._e, self.percentile))
            self.p_heading_error_rad = float(np.percentile(self._h, self.percentile))
