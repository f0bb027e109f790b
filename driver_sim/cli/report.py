# SPDX-License-Identifier: Apache-2.0
"""Write PNG figures and an HTML index of a results store (thesis chapter 5 figures)."""

from __future__ import annotations

import argparse
import sys

from driver_sim.cli.common import Progress, emit

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim report``."""
    p.add_argument('--store', default='results.sqlite',
                   help='results database (driver-sim identify --store)')
    p.add_argument('store_positional', nargs='?', default=None, metavar='STORE',
                   help='deprecated: the store as a positional argument (use --store)')
    p.add_argument('--delay-s', type=float, default=None, metavar='S',
                   help="delay of the weight figures (default: per model, the tau' with the "
                        'lowest mean Xi(eps) of its unflagged fits)')
    p.add_argument('--out', required=True, help='directory for index.html and the figures')
    p.add_argument('--validation', default=None,
                   help='a Table 4.2 comparison to include (docs/validation.md)')
    p.add_argument('--time-histories', type=int, default=6,
                   help='fits re-predicted for delta vs delta\' figures')
    p.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Write the report."""
    from driver_sim.offline.report import REPORT_SECTIONS, write_report

    if args.store_positional is not None:
        print('driver-sim report: the positional STORE is deprecated; use --store',
              file=sys.stderr)
        args.store = args.store_positional
    index = write_report(args.store, args.out, max_time_histories=args.time_histories,
                         validation_md=args.validation, delay_s=args.delay_s,
                         progress=None if args.json else Progress(
                             REPORT_SECTIONS, unit='sections', label='report'))
    emit({'index': str(index)}, as_json=args.json, text=f'wrote {index}')
    return 0
