# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the analytic path-error prediction (issue 14, item 1); prints ONE JSON line.

Usage::

    PYTHONPATH=. .venv/bin/python bench/path_error.py [--seeds 40] [--models G_I,G_IV,G_VII]

1. **Cost**: the typical driver of Table 5.4 (scheduled weights, 0.2 s delay, 7.24 deg M
   noise), rho_95 over the speed grid 5-60 m/s (1 m/s bands, 56 speeds) on each of the 25
   chapter-2 curves: the first curve (every band designed, one Lyapunov solve per band)
   and the 24 others (cached loops: one LU solve per speed and curve).
2. **Accuracy, per curve and directly**: for each model and speed, `--seeds` noisy
   closed-loop drives over one curve of each chapter-2 radius (Figure 2.4 geometry); the
   pooled 95th percentile of |e_y| in each constant-radius part against the prediction
   through the curve (`PathErrorPredictor.along_road`). The unit test pools the noise over
   whole drives instead (a few seeds cannot pin one curve's 95th percentile to 10 %).

The machine may be shared: the load average is printed with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from dataclasses import replace

import numpy as np

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.predicted_path_error import PathErrorPredictor
from driver_sim.core.road_generators import CH2_RADII_M, chapter2_experiment
from driver_sim.core.speed_control import TABLE_5_4_TYPICAL, FreeSpeedDriver, SpeedChoiceParams
from driver_sim.core.speed_curves import constant_radius_sections
from driver_sim.errors import DriverSimWarning
from driver_sim.io.params_file import params_for, virtual_driver_from_mapping


def _typical():
    return virtual_driver_from_mapping(params_for('params/drivers/typical.yaml',
                                                  'virtual_driver'), source='typical')[0]


def grid_cost() -> dict[str, float]:
    """Step 1: milliseconds per speed grid."""
    params = _typical()
    road = chapter2_experiment(rng=np.random.default_rng(2006))
    sc = SpeedChoiceParams(weight_schedule=TABLE_5_4_TYPICAL)
    gains = FreeSpeedDriver(params, sc, road)._design   # the driver's scheduled designs
    pred = PathErrorPredictor(params, gains_for=gains)
    speeds = np.arange(5.0, 61.0)
    sections = constant_radius_sections(road)
    t0 = time.perf_counter()
    pred.percentile_grid(speeds, 1.0 / sections[0]['radius_m'])
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    for sec in sections[1:]:
        pred.percentile_grid(speeds, sec['direction'] / sec['radius_m'])
    rest = (time.perf_counter() - t0) / (len(sections) - 1)
    return {'grid_speeds': int(speeds.size), 'first_curve_ms': round(1e3 * first, 1),
            'cached_curve_ms': round(1e3 * rest, 2)}


def accuracy(models: list[str], seeds: int) -> dict[str, object]:
    """Step 2: relative error of rho_95 per curve, direct Monte Carlo."""
    road = chapter2_experiment(rng=np.random.default_rng(1), widths_m=(3.2,),
                               radii_m=CH2_RADII_M, straight_m=150.0)
    sections = constant_radius_sections(road)
    out: dict[str, object] = {}
    for model in models:
        base = _typical()
        params = replace(base, driver=base.driver.replace(model=model))
        pred = PathErrorPredictor(params)
        for speed in (15.0, 20.0, 25.0):
            duration = (float(road.s_m[-1]) - speed * 5.0) / speed
            runs = [simulate_closed_loop(road, params, speed_mps=speed, duration_s=duration,
                                         rng=np.random.default_rng(s)) for s in range(seeds)]
            errs = []
            for sec in sections:
                a, b = sec['s_start_m'], sec['s_end_m']
                pooled = np.concatenate([r.lateral_error_m[(r.s_m >= a) & (r.s_m < b)]
                                         for r in runs])
                sim = float(np.percentile(np.abs(pooled), 95.0))
                errs.append(pred.along_road(road, speed, a, b).percentile_m(95.0) / sim - 1.0)
            out[f'{model}@{speed:g}'] = {'max_abs_rel_err': round(float(np.max(np.abs(errs))),
                                                                  3),
                                         'mean_rel_err': round(float(np.mean(errs)), 3)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, default=40)
    ap.add_argument('--models', default='G_I,G_IV,G_VII')
    args = ap.parse_args()
    warnings.simplefilter('ignore', DriverSimWarning)
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    figures = {'bench': 'path_error', **grid_cost(),
               'rho95_vs_monte_carlo': accuracy(args.models.split(','), args.seeds),
               'seeds': args.seeds, 'wall_s': 0.0,
               'load_avg_1min': [round(load_before, 2), round(os.getloadavg()[0], 2)]}
    figures['wall_s'] = round(time.perf_counter() - t0, 1)
    print(json.dumps(figures))


if __name__ == '__main__':
    main()
