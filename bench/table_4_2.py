# SPDX-License-Identifier: Apache-2.0
"""Run ``driver-sim validate`` for every row of Table 4.2 and write docs/validation.md.

Usage: python bench/table_4_2.py [--trials 50] [--seed 0] [--out docs/validation.md]

Each row: the thesis's settings (Table 4.1/4.2 caption: chi_cut 0.05, gamma -2, kappa 5e-5,
Xi(eta) = 10 deg coloured by M, tau = tau' = 0.2 s, truth {q_y, q_theta} = {0.05, 5},
omega_n = 1 Hz, an identified [2/2] noise model for G_I-G_V and [4/4] for G_VI-G_VIII),
100 s tracks, one fresh road and noise sequence per trial.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

for _k in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_k, '1')

from driver_sim.errors import DriverSimWarning  # noqa: E402
from driver_sim.identification.validation import TABLE_4_2, validate  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _quiet() -> None:
    warnings.simplefilter('ignore', DriverSimWarning)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--trials', type=int, default=50)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--out', default=str(REPO / 'docs' / 'validation.md'))
    args = ap.parse_args()
    _quiet()
    rows = []
    t_all = time.monotonic()
    ctx = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(args.workers, mp_context=ctx, initializer=_quiet) as pool:
        for (model, speed), thesis in TABLE_4_2.items():
            t0 = time.monotonic()
            res = validate(model, speed, args.trials, args.seed, map_fn=pool.map)
            rows.append((model, speed, res, thesis, time.monotonic() - t0))
            print(json.dumps({'model': model, 'speed_mps': speed, 'mu_err': res.mu_err,
                              'sigma_err': res.sigma_err, 'flagged': res.n_flagged,
                              'wall_s': round(time.monotonic() - t0, 1)}), flush=True)
    total = time.monotonic() - t_all
    names = {'q_y': 'q_y', 'q_theta': 'q_θ', 'nms_freq_hz': 'ω_n', 'nms_damping': 'ξ'}
    lines = [
        '# Validation of the identification against Table 4.2',
        '',
        'Odhams (2006) validated the direct prediction-error method by identifying a known '
        'LQR driver simulated on fresh random roads (section 4.2.6). This table repeats that '
        'for every row of Table 4.2 with the thesis\'s settings (Table 4.1 and the Table 4.2 '
        'caption: χ_cut = 0.05 cycles/m, γ = −2, κ = 5·10⁻⁵; driver noise coloured by M at '
        'Ξ(η) = 10°; τ = τ\' = 0.2 s; truth {q_y, q_θ} = {0.05, 5}, ω_n = 1 Hz, ξ = 0.707 for '
        'G_V and 0.45 for G_VI–G_VIII; an identified noise model of order [2/2] for G_I–G_V '
        'and [4/4] for G_VI–G_VIII; at most 8 iterations; 100 s tracks; the NMS states of '
        'G_VI–G_VIII taken from the simulation, as in the thesis\'s validation).',
        '',
        'μ_err is the error of the mean (eq. 4.26) ± its standard error; σ_err the standard '
        'deviation (eq. 4.27); both in % of the true value. Thesis values in brackets.',
        '',
        f'Made with `python bench/table_4_2.py --trials {args.trials} --seed {args.seed}` '
        f'({args.trials} trials per row, {total / 60:.1f} min on {args.workers} processes, '
        f'{time.strftime("%Y-%m-%d")}).',
        '',
        '| model | U (m/s) | parameter | μ_err % | σ_err % | flagged |',
        '|---|---|---|---|---|---|',
    ]
    for model, speed, res, thesis, _ in rows:
        for i, p in enumerate(res.mu_err):
            tm = thesis.mu_err.get(p)
            ts = thesis.sigma_err.get(p)
            lines.append(
                f'| {model if i == 0 else ""} | {speed:g} | {names.get(p, p)} | '
                f'{res.mu_err[p]:+.1f} ± {res.mu_err_se[p]:.1f} [{tm:+.1f}] | '
                f'{res.sigma_err[p]:.1f} [{ts:.1f}] | '
                f'{f"{res.n_flagged}/{res.trials}" if i == 0 else ""} |')
    lines += ['', 'Flags are mostly `not_converged` (estimates still moving after 8 '
              'iterations) for the NMS models; the fits are counted anyway, as in Table 4.2, '
              'where outliers "correct the mean" (section 4.2.6.6).', '']
    Path(args.out).write_text('\n'.join(lines))
    print(f'wrote {args.out}', file=sys.stderr)


if __name__ == '__main__':
    main()
