# SPDX-License-Identifier: Apache-2.0
"""Predict a stored fit on another trial (cross-validation, MATLAB's ``compare``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from driver_sim.cli.common import emit
from driver_sim.cli.results import fit_id
from driver_sim.errors import ConfigError
from driver_sim.io.results_store import ResultsStore

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim compare``."""
    p.add_argument('bag', help='the trial to predict (a bag directory)')
    p.add_argument('--store', default='results.sqlite', help='results database of the fit')
    p.add_argument('--id', type=fit_id, required=True, metavar='N',
                   help='the fit (the first column of `results show`)')
    p.add_argument('--figure', default=None, metavar='PNG',
                   help="write delta vs delta' and the residual tests (two PNGs: PNG and "
                        'PNG with _resid before the suffix)')
    p.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Predict, score and optionally draw."""
    from driver_sim.offline.compare import compare_fit

    store = ResultsStore(args.store, readonly=True)
    try:
        row = store.fit(args.id)
    finally:
        store.close()
    if row['status'] == 'error':
        raise ConfigError(f'fit {args.id} of {args.store} failed ({row["message"]}); it has no '
                          'model to predict with')
    c = compare_fit(row, args.bag)
    out = c.summary()
    if args.figure:
        from driver_sim import plotting
        from driver_sim.offline.report import save_figure
        png = Path(args.figure)
        resid = png.with_name(f'{png.stem}_resid{png.suffix or ".png"}')
        save_figure(plotting.plot_prediction(
            c.distance_m, c.measured_rad, c.predicted_rad,
            label=f"fit {args.id} ({row['model']}) delta': Xi(upsilon) "
                  f'{c.xi_upsilon_deg:.2f} deg, VAF {c.vaf_percent:.1f} %'), png,
            f"fit {args.id} predicted on {Path(args.bag).name}")
        save_figure(plotting.plot_residual_tests(c.diagnostics), resid,
                    f'fit {args.id} on {Path(args.bag).name}: residual tests')
        out['figures'] = [str(png), str(resid)]
    fitted = row.get('xi_upsilon_deg')
    text = (f"fit {args.id} ({row['model']}, tau' = {row['delay_s']} s, fitted on "
            f"{row['bag_path']}) predicted on {args.bag}: Xi(upsilon) = "
            f'{c.xi_upsilon_deg:.3f} deg (fit: '
            f"{'-' if fitted is None else f'{fitted:.3f}'} deg), Xi(eps) = {c.xi_eps_deg:.3f} "
            f'deg, VAF = {c.vaf_percent:.1f} %, N = {c.measured_rad.size}; residual ACF '
            f'{100 * c.diagnostics.acf_outside:.0f} % of lags outside the 99 % bounds'
            + (f"\nfigures: {', '.join(out['figures'])}" if 'figures' in out else ''))
    emit(out, as_json=args.json, text=text)
    return 0
