# SPDX-License-Identifier: Apache-2.0
"""Replay benchmark: frames/s of ``driver-sim replay`` to MP4 and to PNGs; one JSON line.

A virtual driver (G_I, 10 deg of eq. 4.23 noise, 0.2 s loop delay) drives a 4 km Table 5.1
random road at 25 m/s, bagged as ``driver-sim simulate --out`` bags it; then the installed
command (each run its own process: ShowBase is one per process) renders ``--duration-s``
of it with the overlay at 800x450 and 1280x720, to MP4 (H.264, PyAV) and to PNGs. Reported
per run: the command's own frames/s (rendering, read-back, encoding and writing; the first
frames build the scene's chunks) and the wall time of the whole process (start-up too).

Run from the repository root after ``make setup``:
``.venv/bin/python bench/replay.py [--duration-s 10]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SIZES = ((800, 450), (1280, 720))


def _cli(*argv: str) -> tuple[dict[str, object], float]:
    exe = Path(sys.executable).with_name('driver-sim')
    start = time.monotonic()
    out = subprocess.run([str(exe), *argv, '--json'], capture_output=True, text=True,
                         check=False, cwd=REPO, env={**os.environ})
    wall = time.monotonic() - start
    if out.returncode != 0:
        raise SystemExit(f'driver-sim {" ".join(argv)} failed: {out.stderr.strip()}')
    return json.loads(out.stdout.strip().splitlines()[-1]), wall


def main() -> None:
    """Simulate, replay at both sizes to both outputs, print one JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration-s', type=float, default=10.0, help='seconds of video per run')
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory(prefix='bench_replay_') as tmp:
        bag = Path(tmp) / 'bag'
        _cli('simulate', '--road', 'random', '--seed', '3', '--length-m', '4000',
             '--speed-mps', '25', '--duration-s', str(args.duration_s + 5.0), '--delay-s',
             '0.2', '--noise-deg', '10', '--out', str(bag))
        for w, h in SIZES:
            for kind in ('mp4', 'png'):
                target = (['--out', str(Path(tmp) / f'v{w}.mp4')] if kind == 'mp4'
                          else ['--frames', str(Path(tmp) / f'f{w}')])
                d, wall = _cli('replay', str(bag), *target, '--width', str(w), '--height',
                               str(h), '--end-s', str(args.duration_s), '--overlay',
                               '--force')
                runs.append({'size': f'{w}x{h}', 'output': kind, 'frames': d['frames'],
                             'frames_per_s': round(float(d['frames_per_s']), 1),  # type: ignore[arg-type]
                             'process_wall_s': round(wall, 2)})
    print(json.dumps({'bench': 'replay', 'fps_hz': 30.0, 'duration_s': args.duration_s,
                      'runs': runs, 'machine': {'cpus': os.cpu_count(),
                                                'python': platform.python_version(),
                                                'load_1min': os.getloadavg()[0]}}))


if __name__ == '__main__':
    main()
