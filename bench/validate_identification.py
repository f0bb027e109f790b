# SPDX-License-Identifier: Apache-2.0
"""Table 4.2 validation of the identification: one JSON line per (model, speed, variant).

Usage::

    PYTHONPATH=. .venv/bin/python bench/validate_identification.py --trials 50 --workers 2
    PYTHONPATH=. .venv/bin/python bench/validate_identification.py --rows G_I:20 G_I:50

Each line holds mu_err, its standard error, sigma_err, the median Gauss-Newton standard
error (as % of truth), the thesis's row, flag counts and timings. Variants: ``arma`` (the
thesis's procedure), ``white`` (H' = 1 on coloured noise, section 4.2.1.2), for the NMS
models ``measured`` (NMS states from the measured steer, section 5.1.3), and for G_I only
``perfect`` (H' = M given, not fitted) and ``white_tau0`` / ``arma_tau0`` (the Figure 4.7
conditions of Table 4.1: tau = tau' = 0).
"""

from __future__ import annotations

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')   # one core per process
os.environ.setdefault('OMP_NUM_THREADS', '1')

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

from driver_sim.core.noise import NoiseParams, noise_filter  # noqa: E402
from driver_sim.errors import DriverSimWarning  # noqa: E402
from driver_sim.identification import FitOptions, NoiseModel  # noqa: E402
from driver_sim.identification.validation import TABLE_4_2, validate  # noqa: E402

DEFAULT_ROWS = [f'{m}:{int(u)}' for m, u in TABLE_4_2]
NMS_MODELS = ('G_V', 'G_VI', 'G_VII', 'G_VIII')


def _quiet_init() -> None:
    warnings.simplefilter('ignore', DriverSimWarning)


def _round(d: dict[str, float]) -> dict[str, float]:
    return {k: round(float(v), 2) for k, v in d.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trials', type=int, default=50)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--seed', type=int, default=2006)
    parser.add_argument('--rows', nargs='*', default=DEFAULT_ROWS,
                        help='model:speed pairs (default: every Table 4.2 row)')
    parser.add_argument('--variants', nargs='*',
                        default=['arma', 'white', 'measured', 'perfect', 'white_tau0',
                                 'arma_tau0'])
    args = parser.parse_args()
    _quiet_init()
    with ProcessPoolExecutor(args.workers, initializer=_quiet_init) as ex:
        for row in args.rows:
            model, speed = row.split(':')
            for variant in args.variants:
                if variant == 'measured' and model not in NMS_MODELS:
                    continue
                if variant != 'arma' and variant != 'measured' and not row.startswith('G_I:'):
                    continue
                kw: dict[str, object] = {}
                if variant.startswith('white'):
                    kw['noise_model'] = 'white'
                if variant.endswith('tau0'):
                    kw['delay_s'] = 0.0
                if variant == 'measured':
                    kw['nms_states'] = 'measured'
                if variant == 'perfect':
                    m_filter = NoiseModel.from_filter(*noise_filter(NoiseParams(), 0.05))
                    kw['options'] = FitOptions(noise_model='fixed', fixed_noise_model=m_filter)
                t0 = time.perf_counter()
                r = validate(model, float(speed), args.trials, args.seed, map_fn=ex.map, **kw)
                print(json.dumps({
                    'model': model, 'speed_mps': float(speed), 'variant': variant,
                    'trials': r.trials, 'mu_err': _round(r.mu_err),
                    'mu_err_se': _round(r.mu_err_se), 'sigma_err': _round(r.sigma_err),
                    'median_gn_se_pct': _round(r.median_se),
                    'thesis_mu_err': r.thesis.mu_err if r.thesis else None,
                    'thesis_sigma_err': r.thesis.sigma_err if r.thesis else None,
                    'n_flagged': r.n_flagged, 'flags': r.flag_counts,
                    'median_fit_s': round(r.median_wall_time_s, 3),
                    'elapsed_s': round(time.perf_counter() - t0, 1)}), flush=True)


if __name__ == '__main__':
    main()
