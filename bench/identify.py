# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the driver identification; prints ONE JSON line.

Usage::

    PYTHONPATH=. .venv/bin/python bench/identify.py [--fits 5] [--naive-fits 1]

For each model G_I-G_VIII: simulate `--fits` 200 s tracks at 20 m/s (chapter-5 road,
chi_cut = 0.1; the driver {0.05, 5}, omega_n = 1 Hz, tau = 0.2 s, Xi(eta) = 10 deg
M-coloured noise), drop the first 10 s and identify each with tau' = 0.2 s, the [2/2]
noise model and up to 10 iterations, NMS states from the measured steer (the real-data
setting). Reported per model: median fit time (one core), evaluations and iterations.

The naive path fits the same first track with the dense DARE (``driver_gains(...,
solver='dense')``) and every regressor rebuilt at each evaluation; its time and its
largest relative parameter difference from the fast path are reported side by side.

The delay study of section 5.2 (6 delays x 7 models x 150 tracks = 6300 fits) is
projected twice: from the one-core per-fit times of a 6-delay sweep of each model, split
over 2 cores, and from the measured throughput of the same sweeps run by a 2-process pool
(``driver-sim study`` measures it for real). The sweep's fits are chained (each delay
starts from the last one's estimate and H'); the unchained per-fit times are printed
beside them.
The machine may be shared: the load average is reported with the times.
"""

from __future__ import annotations

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')   # one core per process
os.environ.setdefault('OMP_NUM_THREADS', '1')

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402

from driver_sim.core.closed_loop import simulate_closed_loop  # noqa: E402
from driver_sim.core.driver_model import DRIVER_MODELS, DriverParams  # noqa: E402
from driver_sim.core.lqr_driver import VirtualDriverParams  # noqa: E402
from driver_sim.core.noise import NoiseParams  # noqa: E402
from driver_sim.core.road_generators import RandomRoadParams, random_road  # noqa: E402
from driver_sim.errors import DriverSimWarning  # noqa: E402
from driver_sim.identification import (  # noqa: E402
    FitOptions,
    IdentificationData,
    fit_delay_sweep,
    fit_driver_model,
    from_simulation,
)

SPEED_MPS = 20.0
TRACK_S = 200.0
DELAYS_S = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
STUDY_MODELS = ('G_I', 'G_II', 'G_III', 'G_IV', 'G_V', 'G_VII', 'G_VIII')   # no G_VI (5.1.3)
STUDY_TRACKS = 150
CORES = 2
FAST = FitOptions(noise_order=(2, 2))
NAIVE = FitOptions(noise_order=(2, 2), solver='dense', reuse_products=False)


def _quiet() -> None:
    warnings.simplefilter('ignore', DriverSimWarning)


def _track(model: str, index: int) -> IdentificationData:
    rng = np.random.default_rng(np.random.SeedSequence(2006, spawn_key=(
        list(DRIVER_MODELS).index(model), index)))
    driver = DriverParams(model)
    road = random_road(SPEED_MPS * (TRACK_S + 5.0), RandomRoadParams(), rng=rng)
    vp = VirtualDriverParams(driver=driver, loop_delay_s=0.2,
                             noise=NoiseParams(rms_rad=float(np.deg2rad(10.0))))
    sim = simulate_closed_loop(road, vp, speed_mps=SPEED_MPS, duration_s=TRACK_S, rng=rng)
    return from_simulation(sim, skip_s=10.0)


def _sweep(job: tuple[str, IdentificationData], chain: bool = True) -> float:
    _quiet()
    model, data = job
    return sum(f.wall_time_s for f in fit_delay_sweep(data, model, DELAYS_S, options=FAST,
                                                      chain=chain))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--fits', type=int, default=5, help='tracks per model')
    parser.add_argument('--naive-fits', type=int, default=1, help='naive fits per model')
    args = parser.parse_args()
    _quiet()
    load_start = os.getloadavg()[0]
    started = time.perf_counter()
    tracks = {m: [_track(m, i) for i in range(args.fits)] for m in DRIVER_MODELS}
    fit_driver_model(tracks['G_I'][0], 'G_I', options=FAST)       # warm the imports
    per_model: dict[str, dict[str, object]] = {}
    for model, datas in tracks.items():
        fits = [fit_driver_model(d, model, options=FAST) for d in datas]
        entry: dict[str, object] = {
            'median_s': round(statistics.median(f.wall_time_s for f in fits), 4),
            'max_s': round(max(f.wall_time_s for f in fits), 4),
            'median_evals': int(statistics.median(f.n_evals for f in fits)),
            'median_iterations': int(statistics.median(f.iterations for f in fits)),
            'flagged': sum(1 for f in fits if f.flags)}
        naive = [fit_driver_model(d, model, options=NAIVE) for d in datas[:args.naive_fits]]
        if naive:
            diff = max(abs(n.parameters[k] / f.parameters[k] - 1.0)
                       for n, f in zip(naive, fits, strict=False) for k in f.parameters)
            n_med = statistics.median(n.wall_time_s for n in naive)
            entry.update({'naive_median_s': round(n_med, 3),
                          'speedup': round(n_med / float(entry['median_s']), 1),
                          'naive_max_rel_param_diff': float(f'{diff:.2g}')})
        per_model[model] = entry
    sweep_per_fit, independent_per_fit = {}, {}
    for model in STUDY_MODELS:
        sweep_per_fit[model] = _sweep((model, tracks[model][0])) / len(DELAYS_S)
        independent_per_fit[model] = _sweep((model, tracks[model][0]), chain=False) / len(
            DELAYS_S)
    one_core_s = STUDY_TRACKS * len(DELAYS_S) * sum(sweep_per_fit.values())
    jobs = [(m, tracks[m][0]) for m in STUDY_MODELS]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(CORES, initializer=_quiet) as ex:
        list(ex.map(_sweep, jobs))
    pool_s = time.perf_counter() - t0
    n_pool_fits = len(jobs) * len(DELAYS_S)
    study_fits = STUDY_TRACKS * len(DELAYS_S) * len(STUDY_MODELS)
    print(json.dumps({
        'benchmark': 'identification', 'track_s': TRACK_S, 'speed_mps': SPEED_MPS,
        'noise_order': [2, 2], 'fits_per_model': args.fits,
        'per_model': per_model,
        'g_i_median_s': per_model['G_I']['median_s'], 'g_i_target_s': 0.1,
        'delay_study': {
            'fits': study_fits, 'per_fit_s_over_delays': {
                m: round(v, 4) for m, v in sweep_per_fit.items()},
            'per_fit_s_over_delays_unchained': {
                m: round(v, 4) for m, v in independent_per_fit.items()},
            'chained_over_unchained': round(
                sum(sweep_per_fit.values()) / sum(independent_per_fit.values()), 3),
            'projected_min_2_cores_from_1_core_times': round(one_core_s / CORES / 60.0, 1),
            'projected_min_2_process_pool_measured': round(
                study_fits * pool_s / n_pool_fits / 60.0, 1),
            'target_min': 20.0},
        'load_average_start_end': [round(load_start, 2), round(os.getloadavg()[0], 2)],
        'bench_elapsed_s': round(time.perf_counter() - started, 1)}))


if __name__ == '__main__':
    main()
