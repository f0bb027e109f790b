# SPDX-License-Identifier: Apache-2.0
"""``driver-sim speed-choice``: print, tabulate and plot the chapter-2 speed-choice analysis.

The analysis itself (bags -> curves -> fits of every model) is
``analysis.speed_choice.analyse_speed_choice``; this command formats its result (text or
JSON), writes the curves as CSV and draws the figures.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

from driver_sim.analysis.speed_choice import (
    SpeedChoiceAnalysis,
    analyse_speed_choice,
    path_error_weights,
)
from driver_sim.cli.common import emit, load_vehicle
from driver_sim.core.speed_curves import CurveObservation
from driver_sim.core.speed_models import SPEED_MODELS
from driver_sim.io.params_file import (
    params_for,
    speed_choice_from_mapping,
    virtual_driver_from_mapping,
)

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim speed-choice``."""
    p.add_argument('bags', nargs='+', metavar='BAG_OR_DIR',
                   help='free-speed trial bags, or directories holding them')
    p.add_argument('--models', default='all',
                   help=f'comma-separated, or all (default): {", ".join(SPEED_MODELS)}')
    p.add_argument('--csv', metavar='FILE', default=None,
                   help='write one row per curve (radius_m, width_m, mean_speed_mps, ...)')
    p.add_argument('--plot', metavar='DIR', default=None,
                   help='write Figures 2.6/2.9/2.13-style PNGs (needs matplotlib)')
    p.add_argument('--path-error-driver', metavar='YAML', default=None,
                   help='also fit the path-error hypothesis (section 2.3): W2, W3 of J = W1 '
                        'rho/tol + W2 Gamma + W3/U for a driver who predicts its error as '
                        'this steering model would (params/drivers/*.yaml; for a subject: '
                        'its identified model)')
    p.add_argument('--path-error-choice', metavar='YAML', default=None,
                   help='with --path-error-driver: its speed choice (W1, prior, percentile, '
                        'steering-weight schedules), e.g. params/drivers/'
                        'speed_choice_path_error.yaml; default: the path-error defaults '
                        "with no schedule (the driver's own weights at every speed)")
    p.add_argument('--vehicle', metavar='YAML', default=None,
                   help='with --path-error-driver: the vehicle (default: Table A.6.2)')
    p.add_argument('--json', action='store_true', help='one JSON object')


def _models(text: str) -> list[str] | None:
    """The --models value as names; None for all."""
    return None if text == 'all' else [m.strip() for m in text.split(',')]


def _curve_row(bag: Path, c: CurveObservation) -> dict[str, Any]:
    return {'bag': str(bag), 'radius_m': c.radius_m, 'width_m': c.width_m,
            'direction': c.direction, 's_start_m': c.s_start_m, 's_end_m': c.s_end_m,
            'mean_speed_mps': c.mean_speed_mps, 'lateral_accel_mps2': c.lateral_accel_mps2,
            'p95_lateral_error_m': c.lateral_error_percentile_m(95.0),
            'samples': int(c.lateral_error_m.size)}


def run(args: argparse.Namespace) -> int:
    """Analyse the bags, print the tables, write the CSV and figures asked for."""
    result = analyse_speed_choice(args.bags, models=_models(args.models))
    out = _output(result)
    rows = out['curves']
    if args.csv:
        with open(args.csv, 'w', newline='') as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    if args.path_error_driver:
        out['path_error_weights'] = _weights(result, args)
    if args.plot:
        from driver_sim.plotting import save_speed_choice_figures

        out['figures'] = [str(p) for p in save_speed_choice_figures(result.curves, args.plot)]
    emit(out, as_json=args.json, text=_text(out))
    return 0


def _weights(result: SpeedChoiceAnalysis, args: argparse.Namespace) -> dict[str, Any]:
    """--path-error-driver: the fitted weights as a dict."""
    driver = virtual_driver_from_mapping(params_for(args.path_error_driver),
                                         source=args.path_error_driver)[0]
    sc = None
    if args.path_error_choice:
        sc = speed_choice_from_mapping(params_for(args.path_error_choice).get('speed_choice'),
                                       source=args.path_error_choice)
    fit = path_error_weights(result.curves, driver, sc, vehicle=load_vehicle(args.vehicle))
    return {'w_path_error': fit.w_path_error, 'w_lateral_accel': fit.w_lateral_accel,
            'w_time': fit.w_time, 'std_errors': fit.std_errors,
            'rms_speed_error_mps': fit.rms_speed_error_mps,
            'predicted_speeds_mps': [float(v) for v in fit.predicted_speeds_mps]}


def _output(result: SpeedChoiceAnalysis) -> dict[str, Any]:
    """The result as the command's JSON object (curves as rows, fits as dicts)."""
    out: dict[str, Any] = {
        'curves': [_curve_row(b, c) for b, c in zip(result.curve_bags, result.curves)],
        'fits': {m: [_fit_dict(f) for f in fits] for m, fits in result.fits.items()}}
    if result.risk_percentiles is not None:
        out['risk_percentiles'] = {str(w): v for w, v in result.risk_percentiles.items()}
        out['prediction_errors'] = result.prediction_errors
    return out


def _fit_dict(f: Any) -> dict[str, Any]:
    return {'model': f.model, 'equation': f.equation, 'group': f.group,
            'coefficients': f.coefficients, 'r2': f.r2, 'n_curves': f.n_curves,
            'rms_speed_error_mps': f.rms_speed_error_mps}


def _text(out: dict[str, Any]) -> str:
    lines = [f"{len(out['curves'])} curves", '   R [m]  W [m]  mu(U_cc) [m/s]  Gamma_cc '
             '[m/s^2]  p95 |e| [m]']
    for r in out['curves']:
        lines.append(f"  {r['radius_m']:6.0f}  {r['width_m']:5.1f}  {r['mean_speed_mps']:14.2f}"
                     f"  {r['lateral_accel_mps2']:16.2f}  {r['p95_lateral_error_m']:11.3f}")
    for model, fits in out['fits'].items():
        if not fits:
            lines.append(f'{model}: too few curves per group')
            continue
        lines.append(f"{model} (eq. {fits[0]['equation']}):")
        for f in fits:
            coef = ', '.join(f'{k}={v:.4g}' for k, v in f['coefficients'].items())
            r2 = 'r2 n/a' if f['r2'] is None else f"r2={f['r2']:.2f}"
            lines.append(f"  {f['group']:>14}: {coef}; {r2}, RMS speed error "
                         f"{f['rms_speed_error_mps']:.2f} m/s")
    if 'risk_percentiles' in out:
        lam = ', '.join(f'W={w}: {v:.0f}%' for w, v in out['risk_percentiles'].items())
        lines.append(f'within (W - W_v)/2 (eq. 2.7, Figure 2.27): {lam}')
        for name, e in out['prediction_errors'].items():
            lines.append(f"prediction error {name}: mean {e['mean_mps']:.2f}, std "
                         f"{e['std_mps']:.2f} m/s (Table 2.10)")
    if 'path_error_weights' in out:
        w = out['path_error_weights']
        se = w['std_errors']
        lines.append(f"path-error hypothesis (section 2.3), W1 = {w['w_path_error']:g} held: "
                     f"W2 = {w['w_lateral_accel']:.4g} +- {se.get('w_lateral_accel', 0.0):.2g} "
                     f"s^2/m, W3 = {w['w_time']:.4g} +- {se['w_time']:.2g} m/s; RMS speed "
                     f"error {w['rms_speed_error_mps']:.2f} m/s")
    return '\n'.join(lines)
