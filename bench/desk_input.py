# SPDX-License-Identifier: Apache-2.0
"""Desk mode's sampling thread at 200 Hz for 10 s, frames fed at 60 Hz; one JSON line.

`DeskInputPublisher` samples on its own thread while this (the "display") thread feeds a
frame of pointer events every 1/60 s. Reported: samples per second achieved, sample period
p50/p99/max, samples skipped after stalls (``overruns``), and the age of the newest frame
at each sample p50/p99. Target (reported, not asserted): >= 100 Hz achieved (issue 11).
Run ``python bench/desk_input.py`` from the repository root.
"""

from __future__ import annotations

import json
import platform
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from driver_sim.display.desk_input import DeskEvent, DeskInputPublisher, DeskParams  # noqa: E402

RATE_HZ, FRAME_HZ, DURATION_S = 200.0, 60.0, 10.0


def main() -> int:
    samples: list = []
    frames: list[float] = []
    lock = threading.Lock()

    def publish(sample):
        with lock:
            samples.append((sample.t_s, frames[-1] if frames else float('nan')))

    pub = DeskInputPublisher(DeskParams(rate_hz=RATE_HZ), publish)
    pub.start()
    t0 = time.monotonic()
    k = 0
    while (now := time.monotonic()) - t0 < DURATION_S:
        pub.on_frame([DeskEvent.pointer(640.0 + 300.0 * np.sin(now), 1280.0)])
        with lock:
            frames.append(now)
        k += 1
        time.sleep(max(0.0, t0 + k / FRAME_HZ - time.monotonic()))
    pub.close()
    t = np.array([s[0] for s in samples])
    age = np.array([s[0] - s[1] for s in samples if np.isfinite(s[1])]) * 1e3
    period = np.diff(t) * 1e3
    achieved = float((len(t) - 1) / (t[-1] - t[0]))
    print(json.dumps({
        'bench': 'desk_input', 'rate_hz': RATE_HZ, 'frame_hz': FRAME_HZ,
        'duration_s': DURATION_S, 'samples': len(t), 'achieved_hz': round(achieved, 2),
        'period_ms': {'p50': round(float(np.median(period)), 3),
                      'p99': round(float(np.percentile(period, 99)), 3),
                      'max': round(float(period.max()), 3)},
        'overruns': pub.sampler.overruns,
        'frame_age_at_sample_ms': {'p50': round(float(np.median(age)), 3),
                                   'p99': round(float(np.percentile(age, 99)), 3)},
        'targets_met': {'achieved_ge_100hz': bool(achieved >= 100.0)},
        'python': platform.python_version()}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
