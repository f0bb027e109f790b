# SPDX-License-Identifier: Apache-2.0
"""Frame timing of the display: state age at presentation, frame interval, the summary.

Section 2.1.1 (requirement 1): the visual system's delay should not exceed 40-60 ms;
section 2.1.2 estimates the thesis's at 20 ms, at about 50 Hz. `FrameTimingStats` keeps the
last frames and summarises them for ``/diagnostics``, with a warning below `MIN_RATE_HZ`.
"""

from __future__ import annotations

from collections import deque

import numpy as np

__all__ = ['MIN_RATE_HZ', 'FrameTimingStats']

#: The thesis's display rate (section 2.1.2); below it the summary warns.
MIN_RATE_HZ = 50.0


class FrameTimingStats:
    """Rolling statistics of the last `window` presented frames.

    Parameters
    ----------
    window : int
        Frames kept (e.g. 2 s of frames).
    """

    def __init__(self, window: int = 120) -> None:
        self.frames = 0
        self._age: deque[float] = deque(maxlen=window)
        self._interval: deque[float] = deque(maxlen=window)
        self._render: deque[float] = deque(maxlen=window)

    def add(self, *, state_age_s: float | None, frame_interval_s: float | None,
            render_s: float) -> None:
        """One presented frame (None: no state shown yet / the first frame)."""
        self.frames += 1
        if state_age_s is not None:
            self._age.append(state_age_s)
        if frame_interval_s is not None:
            self._interval.append(frame_interval_s)
        self._render.append(render_s)

    @property
    def rate_hz(self) -> float:
        """Frames per second over the window (0 before two frames)."""
        return 1.0 / float(np.mean(self._interval)) if self._interval else 0.0

    def summary(self) -> tuple[int, str, dict[str, float | int]]:
        """(level 0 ok / 1 warn, message, values) for /diagnostics."""
        def pct(d: deque[float], q: float) -> float:
            return float(np.percentile(d, q)) * 1e3 if d else float('nan')

        values: dict[str, float | int] = {
            'frames': self.frames, 'rate_hz': round(self.rate_hz, 2),
            'state_age_p50_ms': pct(self._age, 50), 'state_age_p95_ms': pct(self._age, 95),
            'frame_interval_p95_ms': pct(self._interval, 95),
            'frame_interval_max_ms': max(self._interval) * 1e3 if self._interval else 0.0,
            'render_p95_ms': pct(self._render, 95)}
        if len(self._interval) >= 10 and self.rate_hz < MIN_RATE_HZ:
            return 1, (f'display runs at {self.rate_hz:.1f} Hz, below {MIN_RATE_HZ:.0f} Hz '
                       '(section 2.1.2): lower width_px/height_px or frame_rate_hz'), values
        return 0, f'{self.rate_hz:.1f} Hz', values
