# SPDX-License-Identifier: Apache-2.0
"""Cost of the sound synthesis per 10 ms audio block (display.audio); one JSON line.

Times `SoundSynth.render` of a 480-sample block (10 ms at 48 kHz) with the tone only (in
the lane) and with the lane buzzer (out of the lane, 15 odd harmonics), plus the audio
callback's conversion to s16 stereo, as `AudioOutput` runs it on SDL's audio thread
(holding the GIL). Each figure: median and p99 over `BLOCKS` blocks, the speed changing
every block, in thread CPU time (the cost) and wall time (which on a shared machine also
holds preemptions). Target (reported, not asserted): the callback's CPU p99 under 1 ms,
i.e. < 10 % of the block, so the GIL it holds does not disturb the 500 Hz vehicle loop.
Run ``python bench/audio.py`` from the repository root.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from driver_sim.display.audio import SoundSynth  # noqa: E402

BLOCK = 480
BLOCKS = 3000


def measure(out_of_lane: bool, convert: bool) -> dict[str, float]:
    """Median and p99 time per block [ms]."""
    synth = SoundSynth()
    synth.set_state(speed_mps=20.0, out_of_lane=out_of_lane)
    wall, cpu = [], []
    for k in range(BLOCKS):
        synth.set_state(speed_mps=20.0 + 10.0 * np.sin(k / 50.0))
        t0, c0 = time.perf_counter(), time.thread_time()
        y = synth.render(BLOCK)
        if convert:
            pcm = np.round(np.clip(y, -1.0, 1.0) * 32767.0).astype('<i2')
            np.repeat(pcm, 2).tobytes()
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - t0)
    w, c = np.array(wall[100:]) * 1e3, np.array(cpu[100:]) * 1e3
    return {'cpu_median_ms': round(float(np.median(c)), 4),
            'cpu_p99_ms': round(float(np.percentile(c, 99)), 4),
            'wall_median_ms': round(float(np.median(w)), 4),
            'wall_p99_ms': round(float(np.percentile(w, 99)), 4)}


def main() -> int:
    rows = {'tone': measure(False, False), 'tone_and_buzzer': measure(True, False),
            'callback_with_buzzer': measure(True, True)}
    block_ms = BLOCK / 48.0
    print(json.dumps({
        'bench': 'audio', 'block_samples': BLOCK, 'block_ms': block_ms,
        'sample_rate_hz': 48000, 'blocks': BLOCKS, 'statistic': 'median, p99', **rows,
        'callback_cpu_share_of_block_p99': round(
            rows['callback_with_buzzer']['cpu_p99_ms'] / block_ms, 4),
        'targets_met': {'callback_cpu_p99_lt_1ms':
                        rows['callback_with_buzzer']['cpu_p99_ms'] < 1.0},
        'python': platform.python_version(), 'numpy': np.__version__}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
