# SPDX-License-Identifier: Apache-2.0
"""The path-error speed-choice driver beside the thesis's subject (issue 14, item 3).

Usage::

    for s in chapter2_path_error chapter2_path_error_cautious chapter2_path_error_aggressive \\
             chapter2_path_error_learning; do
        .venv/bin/driver-sim experiment run params/experiments/$s.yaml --out out
    done
    PYTHONPATH=. .venv/bin/python bench/path_error_study.py out [--figures docs]

Reads the bags of the four shipped sessions under the output directory, analyses each with
the chapter-2 analysis (`analysis.speed_choice.analyse_speed_choice`, what `driver-sim
speed-choice` prints) and prints ONE JSON line: per session the eq. 2.3 surface refitted
(Table 2.1), the Table 2.10 prediction errors, lambda per width (eq. 2.7, Figure 2.27),
the mean curve speed and the time out of lane; for the learning session the mean curve
speed and the mean change of each curve's speed, trial by trial. With ``--figures`` it
writes ``path_error_speed_vs_radius.png`` and ``path_error_learning.png``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from driver_sim.analysis.speed_choice import analyse_speed_choice
from driver_sim.core.speed_models import TABLE_2_1, surface_speed_mps

SESSIONS = ('chapter2_path_error_cautious', 'chapter2_path_error',
            'chapter2_path_error_aggressive', 'chapter2_path_error_learning')

#: The thesis's subject: Table 2.1 (eq. 2.3), Table 2.10, Figure 2.27 (ends only).
THESIS = {'surface': dict(TABLE_2_1), 'table_2_10': {'surface': [0.00, 4.31],
                                                    'path_error': [-1.14, 6.10]},
          'lambda_percent': {'2.4': 55.0, '4.2': 96.0}}


def _bags(directory: Path) -> list[Path]:
    return sorted(p for p in directory.glob('trial_*') if not p.name.endswith('.partial'))


def _summary(bags: list[Path]) -> dict[str, Any]:
    a = analyse_speed_choice(bags)
    surf = a.fits['surface'][0] if a.fits.get('surface') else None
    out_lane = [float(np.mean(np.abs(c.lateral_error_m) > 0.5 * (c.width_m - 2.0)))
                for c in a.curves]
    return {
        'curves': len(a.curves),
        'surface': None if surf is None else {k: round(float(v), 3)
                                              for k, v in surf.coefficients.items()},
        'surface_r2': None if surf is None or surf.r2 is None else round(float(surf.r2), 3),
        'table_2_10': None if a.prediction_errors is None else {
            k: [round(v['mean_mps'], 2), round(v['std_mps'], 2)]
            for k, v in a.prediction_errors.items()},
        'lambda_percent': None if a.risk_percentiles is None else {
            f'{w:g}': round(v, 1) for w, v in a.risk_percentiles.items()},
        'mean_curve_speed_mps': round(float(np.mean([c.mean_speed_mps for c in a.curves])), 2),
        'out_of_lane_percent': round(100.0 * float(np.mean(out_lane)), 1),
    }, a


def _learning(bags: list[Path]) -> dict[str, Any]:
    speeds = []
    for bag in bags:
        a = analyse_speed_choice([bag], models=['surface'])
        speeds.append([c.mean_speed_mps for c in a.curves])
    u = np.array(speeds)
    return {'mean_curve_speed_mps': [round(float(v), 2) for v in u.mean(axis=1)],
            'mean_abs_change_mps': [round(float(v), 2)
                                    for v in np.mean(np.abs(np.diff(u, axis=0)), axis=1)],
            'speeds_mps': u}


def _figures(analyses: dict[str, Any], learning: np.ndarray, out: Path) -> list[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    radii = np.linspace(60.0, 270.0, 50)
    for ax, name in zip(axes, SESSIONS[:3]):
        a = analyses[name]
        for i, w in enumerate(sorted({c.width_m for c in a.curves})):
            col = f'C{i}'
            cs = [c for c in a.curves if c.width_m == w]
            ax.plot([c.radius_m for c in cs], [c.mean_speed_mps for c in cs], 'o', color=col,
                    label=f'W = {w:g} m')
            ax.plot(radii, surface_speed_mps(radii, w, TABLE_2_1), '-', color=col, lw=0.8)
        ax.set_title(name.replace('chapter2_', ''))
        ax.set_xlabel('radius R [m]')
        ax.grid(alpha=0.3)
    axes[0].set_ylabel('mean curve speed mu(U_cc) [m/s]')
    axes[0].legend(fontsize=7, title='points: virtual; lines: Table 2.1', title_fontsize=7)
    fig.tight_layout()
    p1 = out / 'path_error_speed_vs_radius.png'
    fig.savefig(p1, dpi=90)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    trials = np.arange(1, learning.shape[0] + 1)
    for j in range(learning.shape[1]):
        ax.plot(trials, learning[:, j], '-', color='0.6', lw=0.7)
    ax.plot(trials, learning.mean(axis=1), 'k-o', lw=2, label='mean over the 25 curves')
    ax.set_xticks(trials)
    ax.set_xlabel('pass of the 25-curve course (trial)')
    ax.set_ylabel('mean curve speed [m/s]')
    ax.set_title('pessimistic prior (x2) learning its path error')
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p2 = out / 'path_error_learning.png'
    fig.savefig(p2, dpi=90)
    plt.close(fig)
    return [str(p1), str(p2)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('out', type=Path, help='the directory the sessions were run into')
    ap.add_argument('--figures', type=Path, default=None)
    args = ap.parse_args()
    result: dict[str, Any] = {'bench': 'path_error_study', 'thesis_subject': THESIS}
    analyses = {}
    for name in SESSIONS[:3]:
        result[name], analyses[name] = _summary(_bags(args.out / name))
    learn_bags = _bags(args.out / SESSIONS[3])
    result[SESSIONS[3]], _ = _summary(learn_bags)
    learning = _learning(learn_bags)
    speeds = learning.pop('speeds_mps')
    result[SESSIONS[3]].update(learning)
    if args.figures is not None:
        result['figures'] = _figures(analyses, speeds, args.figures)
    print(json.dumps(result))


if __name__ == '__main__':
    main()
