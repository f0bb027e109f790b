# SPDX-License-Identifier: Apache-2.0
"""Export or list the fits of a results store."""

from __future__ import annotations

import argparse

from driver_sim.cli.common import arg_type, emit
from driver_sim.errors import ConfigError
from driver_sim.io.results_store import ResultsStore
from driver_sim.offline.present import present

__all__ = ['add_arguments', 'fit_id', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim results``."""
    sub = p.add_subparsers(dest='action', metavar='ACTION', required=True)
    e = sub.add_parser('export', help='write every fit to a CSV file (one row per fit)')
    e.add_argument('--store', default='results.sqlite', help='results database')
    e.add_argument('--csv', required=True, help='CSV file to write')
    e.add_argument('--json', action='store_true', help='one JSON line')
    s = sub.add_parser('show', help='list the fits, or one fit in full (--id)')
    s.add_argument('--store', default='results.sqlite', help='results database')
    s.add_argument('--id', type=fit_id, default=None, metavar='N',
                   help='one fit in full: parameters +- SE with units, truth and bias, '
                        'correlation, noise polynomials, Xi, VAF, AIC, residual tests')
    s.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Export or show."""
    store = ResultsStore(args.store, readonly=True)
    try:
        if args.action == 'export':
            n = store.export_csv(args.csv)
            emit({'rows': n, 'csv': args.csv}, as_json=args.json,
                 text=f'wrote {n} fits to {args.csv}')
            return 0
        if args.id is not None:
            row = store.fit(args.id)
            emit({'fit': row}, as_json=args.json, text=present(row))
            return 0
        rows = list(store.rows())
    finally:
        store.close()
    lines = []
    for r in rows:
        trial = '-' if r['trial_index'] is None else r['trial_index']
        delay = '-' if r['delay_s'] is None else f"{r['delay_s']:.2f}"
        head = (f"{r['id']:>5} {r['session'] or '-':>16} trial {trial:>2} {r['model']:<6} "
                f"tau'={delay} {r['status']:<7} ")
        if r['status'] == 'error':
            lines.append(head + (r['message'] or '').splitlines()[0])
        else:
            lines.append(head + f"q_y={r['q_y']:.4g} q_theta={r['q_theta']:.4g} "
                                f"Xi(upsilon)={r['xi_upsilon_deg']:.2f} deg"
                         + (f"  flags: {r['flags']}" if r['flags'] else ''))
    emit({'fits': rows}, as_json=args.json, text='\n'.join(lines) or 'no fits')
    return 0


def _parse_fit_id(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise ConfigError(f'a fit id is a positive integer (the first column of `results '
                          f'show`), got {text!r}')
    return v


#: A fit's id from the command line (argparse ``type=``: a bad one exits 2 naming it).
fit_id = arg_type(_parse_fit_id)
