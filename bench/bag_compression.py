# SPDX-License-Identifier: Apache-2.0
"""Bag size, write and read time with and without zstd chunk compression; ONE JSON line.

Usage::

    .venv/bin/python bench/bag_compression.py [--seconds 100] [--repeats 3]

A closed-loop run of the typical driver (Table 5.4) on a random road at 20 m/s, resampled
to 500 Hz (every stream of a real-time bag at the vehicle's rate: a larger bag than the
graph's, whose steer and driver internals are 20 Hz), is written as an MCAP bag with
``compression='zstd'`` and ``'none'`` side by side, then read back by ``load_trial`` (what
the identification reads). Reported: bytes, write and read wall time (best of the repeats)
and the ratios, with the machine's load.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.io.params_file import params_for, virtual_driver_from_mapping
from driver_sim.io.simulation_file import write_simulation_bag
from driver_sim.io.trial_data import load_trial

REPO = Path(__file__).resolve().parents[1]


def _at_500_hz(result):  # noqa: ANN001, ANN202
    t = result.time_s
    fine = np.arange(t[0], t[-1], 0.002)
    out = {}
    for f in dataclasses.fields(result):
        v = getattr(result, f.name)
        if isinstance(v, np.ndarray) and v.shape[:1] == t.shape:
            if v.ndim == 1 and v.dtype != bool:
                out[f.name] = np.interp(fine, t, v)
            else:
                idx = np.minimum(np.searchsorted(t, fine, side='right') - 1, t.size - 1)
                out[f.name] = v[idx]
    out['time_s'] = fine
    return dataclasses.replace(result, sample_period_s=0.002, **out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=100.0)
    ap.add_argument('--repeats', type=int, default=3)
    args = ap.parse_args()
    vdp, _ = virtual_driver_from_mapping(params_for(REPO / 'params' / 'drivers' /
                                                    'typical.yaml'), source='typical')
    road = random_road(20.0 * args.seconds + 400.0, RandomRoadParams(),
                       rng=np.random.default_rng(7))
    sim = simulate_closed_loop(road, vdp, speed_mps=20.0, duration_s=args.seconds,
                               rng=np.random.default_rng(7))
    fine = _at_500_hz(sim)
    figures: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ('zstd', 'none'):
            writes, reads = [], []
            for k in range(args.repeats):
                path = Path(tmp) / f'{kind}_{k}'
                t0 = time.perf_counter()
                write_simulation_bag(fine, road, vdp, path, compression=kind)
                writes.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                data = load_trial(path)
                reads.append(time.perf_counter() - t0)
                assert data.stream('vehicle_state')['time_s'].size == fine.time_s.size
            size = sum(f.stat().st_size for f in path.iterdir())
            figures[kind] = {'bytes': size, 'write_s': min(writes), 'read_s': min(reads)}
    z, n = figures['zstd'], figures['none']
    print(json.dumps({
        'bench': 'bag_compression', 'seconds': args.seconds, 'messages_per_topic_hz': 500,
        'zstd': z, 'none': n, 'size_ratio': z['bytes'] / n['bytes'],
        'read_time_ratio': z['read_s'] / n['read_s'],
        'write_time_ratio': z['write_s'] / n['write_s'], 'load_avg': os.getloadavg()[0]}))


if __name__ == '__main__':
    main()
