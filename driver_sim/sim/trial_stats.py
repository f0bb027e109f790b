# SPDX-License-Identifier: Apache-2.0
"""Running per-trial path-error statistics: 95th percentiles and time out of lane."""

from __future__ import annotations

import numpy as np

__all__ = ['TrialStats']


class TrialStats:
    """Accumulate |e_y| and |heading error| after the warm-up (section 5.4.1's rho_95).

    Samples are kept in growing arrays (a 4 km trial at 500 Hz is ~100k floats) and the
    percentiles recomputed every `refresh` samples, so a 500 Hz caller pays O(1) on most
    calls.

    Parameters
    ----------
    percentile : float
        Which percentile (95).
    refresh : int
        Recompute the percentiles after this many new samples (250: every 0.5 s at 500 Hz).
    """

    def __init__(self, percentile: float = 95.0, refresh: int = 250) -> None:
        self.percentile, self.refresh = float(percentile), int(refresh)
        self.reset()

    def reset(self) -> None:
        """Forget everything (new trial)."""
        self._buf = np.empty((2, 4096))
        self._n = 0
        self.buzzer_time_s = 0.0
        self.p_lateral_error_m = 0.0
        self.p_heading_error_rad = 0.0

    def add(self, lateral_error_m: float, heading_error_rad: float, out_of_lane: bool,
            dt_s: float) -> None:
        """One sample after the warm-up, held for `dt_s`."""
        if self._n == self._buf.shape[1]:
            self._buf = np.concatenate((self._buf, np.empty_like(self._buf)), axis=1)
        self._buf[0, self._n] = abs(lateral_error_m)
        self._buf[1, self._n] = abs(heading_error_rad)
        self._n += 1
        if out_of_lane:
            self.buzzer_time_s += dt_s
        if self._n % self.refresh == 0 or self._n < 20:
            self.update()

    def update(self) -> None:
        """Recompute the percentiles now."""
        if self._n:
            p = np.percentile(self._buf[:, :self._n], self.percentile, axis=1)
            self.p_lateral_error_m, self.p_heading_error_rad = float(p[0]), float(p[1])
