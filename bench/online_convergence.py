# SPDX-License-Identifier: Apache-2.0
"""How fast the online estimate converges (issue 13, item 4), and what an update costs.

The typical virtual driver of Table 5.4 (G_I {0.140, 19.4}, tau 0.2 s, 7.24 deg coloured
noise) drives Table 5.1 tracks (4 km random roads, chi_cut 0.1 cycles/m, kappa 5e-5,
gamma -2, 2.5 m lane) at 20 and 40 m/s, offline in the core; each bag is replayed through the
online identifier (`online.identifier.replay_bag`: the node's scheduling and fit path, fits
run in this process) with an update every 10 s after the 10 s warm-up. Prints one JSON line:
per speed and seed, the trial time after which q_y and q_theta stay within 10 % of the final
estimate, and the compute time per update (median, max). ``--figure PNG`` draws estimate
+- standard error against trial time (docs/online_convergence.png).

    PYTHONPATH=. .venv/bin/python bench/online_convergence.py [--seeds 2] [--figure PNG]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.conventions import rad
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.io.simulation_file import write_simulation_bag
from driver_sim.online.identifier import OnlineSpec, replay_bag

TYPICAL = VirtualDriverParams(DriverParams('G_I', q_y=0.14, q_theta=19.4), loop_delay_s=0.2,
                              noise=NoiseParams(rms_rad=rad(7.24), colour='M'))
ROAD = RandomRoadParams(cutoff_cycles_per_m=0.1, psd_magnitude=5e-5, psd_exponent=-2.0)
LENGTH_M = 4000.0


def settle_time_s(times: list[float], values: list[float], final: float,
                  tol: float = 0.1) -> float:
    """The first time after which every value stays within `tol` of `final`."""
    t_settle = times[-1]
    for t, v in zip(reversed(times), reversed(values)):
        if abs(v - final) > tol * abs(final):
            break
        t_settle = t
    return t_settle


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, default=2)
    ap.add_argument('--figure', default=None)
    args = ap.parse_args()
    out = {'bench': 'online_convergence', 'driver': 'Table 5.4 typical (G_I 0.140/19.4)',
           'track_m': LENGTH_M, 'update_period_s': 10.0, 'runs': []}
    curves = {}
    spec = OnlineSpec(models=('G_I',), update_period_s=10.0)
    with tempfile.TemporaryDirectory() as tmp:
        for speed in (20.0, 40.0):
            duration = LENGTH_M / speed - TYPICAL.driver.preview_time_s - 1.0
            for seed in range(args.seeds):
                road = random_road(LENGTH_M + 10 * speed, ROAD,
                                   rng=np.random.default_rng(1000 + seed)).with_metadata(
                    seed=1000 + seed)
                sim = simulate_closed_loop(road, TYPICAL, speed_mps=speed,
                                           duration_s=duration,
                                           rng=np.random.default_rng(2000 + seed))
                bag = write_simulation_bag(sim, road, TYPICAL, Path(tmp) / f'{speed}_{seed}',
                                           metadata={'width_m': 2.5})
                t0 = time.perf_counter()
                est = [e for e in replay_bag(bag, spec) if e.ok]
                wall = time.perf_counter() - t0
                final = est[-1]
                times = [e.stamp_s - float(sim.time_s[0]) for e in est]
                run = {'speed_mps': speed, 'seed': seed, 'trial_s': round(duration, 1),
                       'updates': len(est), 'replay_wall_s': round(wall, 2),
                       'compute_median_s': round(float(np.median([e.compute_s for e in est])),
                                                 3),
                       'compute_max_s': round(max(e.compute_s for e in est), 3),
                       'final': {k: round(v, 4) for k, v in final.parameters.items()}}
                for name in ('q_y', 'q_theta'):
                    vals = [e.parameters[name] for e in est]
                    run[f'settle_10pct_{name}_s'] = round(
                        settle_time_s(times, vals, final.parameters[name]), 1)
                out['runs'].append(run)
                curves[(speed, seed)] = (times, est)
                print(f'{speed:g} m/s seed {seed}: {run}', file=sys.stderr)
    print(json.dumps(out))
    if args.figure:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex='col')
        for j, speed in enumerate((20.0, 40.0)):
            for i, name in enumerate(('q_y', 'q_theta')):
                ax = axes[i][j]
                for seed in range(args.seeds):
                    times, est = curves[(speed, seed)]
                    k = est[0].parameter_names.index(name)
                    v = np.array([e.values[k] for e in est])
                    se = np.array([e.standard_errors[k] for e in est])
                    ax.errorbar(times, v, yerr=se, marker='o', ms=3, capsize=2,
                                label=f'seed {seed}')
                truth = TYPICAL.driver.q_y if name == 'q_y' else TYPICAL.driver.q_theta
                ax.axhline(truth, color='k', lw=0.8, ls='--', label='truth')
                ax.set_title(f'{name} at {speed:g} m/s', fontsize=9)
                ax.grid(alpha=0.3)
                if i == 1:
                    ax.set_xlabel('trial time (s)')
                if j == 0:
                    ax.set_ylabel(f'{name} +- s.e.')
        axes[0][0].legend(fontsize=7)
        fig.suptitle('online G_I estimate of the typical driver (Table 5.4) on Table 5.1 '
                     'tracks, update every 10 s', fontsize=9)
        fig.tight_layout()
        fig.savefig(args.figure, dpi=100)


if __name__ == '__main__':
    main()
