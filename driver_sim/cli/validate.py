# SPDX-License-Identifier: Apache-2.0
"""Reproduce the chapter-4 validation: identify a known driver on fresh roads (Table 4.2)."""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from typing import Any

from driver_sim.cli.common import Progress, arg_type, emit
from driver_sim.core.driver_model import DRIVER_MODELS
from driver_sim.errors import DriverSimWarning
from driver_sim.offline.batch import SINGLE_THREAD_ENV, noise_order_changes, parse_noise_order

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim validate``."""
    p.add_argument('--model', default='G_I', choices=list(DRIVER_MODELS), help='driver model')
    p.add_argument('--speed-mps', type=float, default=20.0, help='U [m/s] (thesis: 20, 50)')
    p.add_argument('--trials', type=int, default=50, help='roads (thesis: 50; 30 for NMS)')
    p.add_argument('--seed', type=int, default=0, help='root seed')
    p.add_argument('--noise-order', type=arg_type(_table_or_order), default='table',
                   help="the noise model H' as identify takes it: nc/na (e.g. 2/2), aic, "
                        "bic or white (H' = 1, section 4.2.1.2); table: Table 4.2's "
                        '(2/2 for G_I-G_V, 4/4 for G_VI-G_VIII)')
    p.add_argument('--noise-model', choices=('arma', 'white'), default=None,
                   help='deprecated: --noise-order white (white) or table (arma)')
    p.add_argument('--workers', type=int, default=0, help='processes (default: one per core)')
    p.add_argument('--json', action='store_true', help='one JSON line')


def _table_or_order(text: str) -> str:
    return 'table' if text.strip().lower() == 'table' else parse_noise_order(text)


def _quiet() -> None:
    warnings.simplefilter('ignore', DriverSimWarning)


def run(args: argparse.Namespace) -> int:
    """Simulate, identify, and print mu_err, sigma_err beside the thesis's row."""
    from driver_sim.identification.validation import default_options, validate

    for k, v in SINGLE_THREAD_ENV.items():
        os.environ.setdefault(k, v)
    if args.noise_model is not None:
        print('driver-sim validate: --noise-model is deprecated; use --noise-order',
              file=sys.stderr)
        args.noise_order = 'white' if args.noise_model == 'white' else 'table'
    workers = args.workers or os.cpu_count() or 1
    _quiet()
    ctx = multiprocessing.get_context('spawn')
    bar = None if args.json else Progress(args.trials, unit='trials', label='validate')
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_quiet) as pool:

        def in_order(fn: Callable[[Any], Any], specs: Iterable[Any]) -> list[Any]:
            futures = [pool.submit(fn, s) for s in specs]
            out = []
            for k, f in enumerate(futures, 1):
                out.append(f.result())
                if bar is not None:
                    bar(k)
            return out

        res = validate(args.model, args.speed_mps, args.trials, args.seed,
                       map_fn=in_order, options=None if args.noise_order == 'table' else
                       replace(default_options(args.model),
                               **noise_order_changes(args.noise_order)))
    thesis = res.thesis
    rows = []
    for name in res.mu_err:
        rows.append({'parameter': name, 'mu_err_percent': res.mu_err[name],
                     'mu_err_se_percent': res.mu_err_se[name],
                     'sigma_err_percent': res.sigma_err[name],
                     'median_standard_error_percent': res.median_se[name],
                     'thesis_mu_err_percent': thesis.mu_err.get(name) if thesis else None,
                     'thesis_sigma_err_percent': thesis.sigma_err.get(name) if thesis else None})
    data = {'model': args.model, 'speed_mps': args.speed_mps, 'trials': res.trials,
            'seed': args.seed, 'noise_order': args.noise_order, 'parameters': rows,
            'flagged': res.n_flagged, 'flag_counts': res.flag_counts,
            'median_fit_time_s': res.median_wall_time_s,
            'thesis_figure': thesis.figure if thesis else None}
    lines = [f'{args.model} at {args.speed_mps:g} m/s, {res.trials} trials (seed {args.seed}, '
             f"noise order {args.noise_order}); Table 4.2 row: "
             f"{'Figure ' + thesis.figure if thesis else 'none'}",
             f"{'':14s}{'mu_err %':>18s}{'sigma_err %':>13s}{'thesis mu':>11s}"
             f"{'thesis sigma':>14s}"]
    for r in rows:
        tm, ts = r['thesis_mu_err_percent'], r['thesis_sigma_err_percent']
        lines.append(f"{r['parameter']:14s}{r['mu_err_percent']:+9.1f} +- "
                     f"{r['mu_err_se_percent']:4.1f}{r['sigma_err_percent']:13.1f}"
                     f"{'' if tm is None else f'{tm:+11.1f}':>11s}"
                     f"{'' if ts is None else f'{ts:14.1f}':>14s}")
    lines.append(f'{res.n_flagged} of {res.trials} fits flagged {res.flag_counts or ""}; '
                 f'median fit {res.median_wall_time_s:.2f} s')
    emit(data, as_json=args.json, text='\n'.join(lines))
    return 0
