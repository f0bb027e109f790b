# SPDX-License-Identifier: Apache-2.0
"""Derived-model validation (section 6.3.2): re-drive each identified driver over its
recorded trial in closed loop and compare with the recording (``offline.rerun``)."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

from driver_sim.cli.common import Progress, emit
from driver_sim.cli.results import fit_id
from driver_sim.errors import ConfigError

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim rerun``."""
    p.add_argument('source', help='a results store (.sqlite: its fits) or a bag (fitted here '
                                  'with --models first, as `driver-sim identify` would)')
    p.add_argument('--id', type=fit_id, action='append', default=None, metavar='N',
                   help='only this fit of the store (repeatable; default every ok or flagged '
                        'fit of a fixed delay)')
    p.add_argument('--models', default='G_I', help='a bag: the models to fit and re-drive')
    p.add_argument('--seeds', type=int, default=10, help='re-drives per fit')
    p.add_argument('--csv', default=None, metavar='CSV', help='write the table')
    p.add_argument('--figures', default=None, metavar='DIR',
                   help='one steer-spectrum figure per fit (recorded inside the band)')
    p.add_argument('--json', action='store_true', help='one JSON line')


def _fits(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The fits to re-drive: a store's rows, or a bag fitted now."""
    src = Path(args.source)
    if src.is_file():
        from driver_sim.io.results_store import ResultsStore

        store = ResultsStore(src, readonly=True)
        try:
            if args.id:
                return [store.fit(i) for i in args.id]
            return [r for r in store.rows() if r['status'] != 'error'
                    and r.get('delay_mode') == 'fixed']
        finally:
            store.close()
    if not src.is_dir():
        raise ConfigError(f'{src} is neither a results store nor a bag directory')
    if args.id:
        raise ConfigError('--id picks fits of a store; with a bag, use --models')
    from driver_sim.offline.batch import make_jobs, run_job

    models = [m.strip() for m in args.models.split(',') if m.strip()]
    rows = []
    for job in make_jobs([src], models, [0.2], sweep=False):
        rows += run_job(job)
    bad = [r for r in rows if r['status'] == 'error']
    if bad:
        raise ConfigError(f"{src}: the fit failed: {bad[0]['message']}")
    return rows


def run(args: argparse.Namespace) -> int:
    """Re-drive, tabulate, draw."""
    from driver_sim.io.trial_data import load_trial
    from driver_sim.offline.rerun import CRITERION, RERUN_STATISTICS, rerun_fit

    fits = _fits(args)
    if not fits:
        raise ConfigError(f'{args.source} has no ok or flagged fit at a fixed delay to re-drive')
    progress = Progress(len(fits), unit='fits', label='driver-sim rerun')
    if args.figures:
        Path(args.figures).mkdir(parents=True, exist_ok=True)
    table, lines = [], []
    for i, row in enumerate(fits, start=1):
        r = rerun_fit(row, load_trial(row['bag_path']), seeds=args.seeds)
        out = {'id': row.get('id'), **r.row()}
        table.append(out)
        stats = ', '.join(
            f"{n} {r.recorded[n]:.3g} vs {r.spread(n)[0]:.3g} +- {r.spread(n)[1]:.2g}"
            for n in RERUN_STATISTICS)
        lines.append(f"fit {row.get('id', '-')} {r.model} {Path(r.bag).name}: "
                     f'{r.verdict.upper()} ({stats}; spectrum inside '
                     f'{100 * r.spectrum_inside:.0f} %)'
                     + (f" -- outside: {'; '.join(r.outside)}" if r.outside else ''))
        if args.figures:
            from driver_sim import plotting
            from driver_sim.offline.report import save_figure

            name = f"rerun_{row.get('id') or i}_{r.model}.png"
            save_figure(plotting.plot_rerun_spectrum(
                r.freqs_hz, r.recorded_psd, r.band_low, r.band_high),
                Path(args.figures) / name, f"fit {row.get('id', '-')} {r.model} on "
                f'{Path(r.bag).name}: recorded vs {r.seeds} re-drives, {r.verdict}')
            out['figure'] = str(Path(args.figures) / name)
        progress(i)
    if args.csv:
        with open(args.csv, 'w', newline='') as fh:
            w = csv.DictWriter(fh, fieldnames=list(table[0]))
            w.writeheader()
            w.writerows(table)
    passed = sum(t['verdict'] == 'pass' for t in table)
    lines.append(f'{passed} of {len(table)} pass; criterion: {CRITERION}')
    emit({'reruns': table, 'criterion': CRITERION}, as_json=args.json, text='\n'.join(lines))
    return 0
