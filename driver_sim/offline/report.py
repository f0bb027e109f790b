# SPDX-License-Identifier: Apache-2.0
"""An HTML report of a results store: the figures of thesis chapter 5 (and Table 4.2).

``driver-sim report results.sqlite --out DIR`` writes ``DIR/index.html`` and PNG figures:

* identified weights vs speed, by lane width and by subject (Figures 5.22-5.26);
* prediction error Xi(upsilon) vs delay tau' per model (Figures 5.2-5.5), for delay sweeps;
* measured delta vs predicted delta' along the track, with the PSD of the prediction error
  and the fitted noise model (Figures 4.13, 5.7-5.12), re-predicted from the bags;
* the identified controllers' preview and state gains (Figures 5.13-5.21);
* the validation table (docs/validation.md), when given.
"""

from __future__ import annotations

import html
import json
import warnings
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from driver_sim.core.lqr_preview import driver_gains
from driver_sim.errors import DriverSimError
from driver_sim.io.results_store import ResultsStore
from driver_sim.offline.stored_fit import driver_params_of

__all__ = ['save_figure', 'write_report']


def save_figure(ax: Any, path: Path, title: str) -> str:
    """Title the axes, save its figure to `path` (PNG, 110 dpi), close it; the file name."""
    ax.set_title(title, fontsize=9)
    ax.figure.tight_layout()
    ax.figure.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(ax.figure)
    return path.name


def write_report(store_path: str | Path, out_dir: str | Path, *, max_time_histories: int = 6,
                 validation_md: str | Path | None = None) -> Path:
    """Write the report; returns the path of index.html.

    Parameters
    ----------
    store_path : str or Path
        A results store (``driver-sim identify --store``).
    out_dir : str or Path
        Directory for index.html and the PNG files (created).
    max_time_histories : int, optional
        How many fits get a delta vs delta' figure (re-predicted from their bags).
    validation_md : str or Path, optional
        A Table 4.2 comparison (docs/validation.md) to include.

    Returns
    -------
    Path
        index.html.
    """
    from driver_sim import plotting

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    store = ResultsStore(store_path, readonly=True)
    rows = [r for r in store.rows() if r['status'] != 'error']
    errors = [r for r in store.rows() if r['status'] == 'error']
    store.close()
    sections: list[tuple[str, list[str], str]] = []
    by_model: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        by_model[r['model']].append(r)
    # weights vs speed at each model's most common delay
    figs = []
    for model, rs in sorted(by_model.items()):
        delays = [r['delay_s'] for r in rs]
        d0 = max(set(delays), key=delays.count)
        sel = [r for r in rs if r['delay_s'] == d0]
        for weight in ('q_y', 'q_theta'):
            for by in ('width_m', 'subject'):
                name = f'weights_{model}_{weight}_by_{by}.png'
                figs.append(save_figure(plotting.plot_weights_vs_speed(sel, weight, by=by),
                                  out / name, f"{model}, tau'={d0:g} s: {weight} vs speed "
                                  f'by {by} (Figs 5.22-5.26)'))
    sections.append(('Identified weights vs speed', figs, ''))
    figs = []
    for model, rs in sorted(by_model.items()):
        if len({r['delay_s'] for r in rs}) > 1:
            figs.append(save_figure(plotting.plot_xi_vs_delay(rs),
                                    out / f'xi_vs_delay_{model}.png',
                                    f"{model}: Xi(upsilon) vs tau' (Figs 5.2-5.5)"))
    sections.append(('Prediction error vs delay', figs,
                     '' if figs else 'No delay sweeps in this store (identify --delays).'))
    sections.append(('Time histories and noise models', _time_histories(
        rows, out, max_time_histories), ''))
    sections.append(('Identified controllers', _controllers(by_model, out), ''))
    table = ''
    if validation_md and Path(validation_md).exists():
        table = f'<pre>{html.escape(Path(validation_md).read_text())}</pre>'
    sections.append(('Validation (Table 4.2)', [], table or 'Not included '
                     '(pass --validation docs/validation.md).'))
    parts = ['<!doctype html><html><head><meta charset="utf-8"><title>driver_sim report'
             '</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}'
             'img{max-width:48%;margin:1%}table{border-collapse:collapse}td,th{border:1px '
             'solid #ccc;padding:2px 6px}</style></head><body>',
             f'<h1>driver_sim identification report</h1><p>{len(rows)} fits from '
             f'{html.escape(str(store_path))}; {len(errors)} failed jobs.</p>']
    for title, images, text in sections:
        parts.append(f'<h2>{html.escape(title)}</h2>')
        if text:
            parts.append(text if text.startswith('<') else f'<p>{html.escape(text)}</p>')
        parts += [f'<img src="{html.escape(img)}" alt="{html.escape(img)}">' for img in images]
    if errors:
        parts.append('<h2>Failed jobs</h2><table><tr><th>bag</th><th>model</th><th>error</th>'
                     '</tr>' + ''.join(
                         f"<tr><td>{html.escape(str(r['bag_path']))}</td><td>{r['model']}</td>"
                         f"<td>{html.escape((r['message'] or '').splitlines()[0])}</td></tr>"
                         for r in errors) + '</table>')
    parts.append('</body></html>')
    index = out / 'index.html'
    index.write_text('\n'.join(parts))
    return index


def _time_histories(rows: list[dict[str, Any]], out: Path, limit: int) -> list[str]:
    from driver_sim import plotting
    from driver_sim.analysis.trial_identification import identification_data_from_trial
    from driver_sim.identification import predict_steer
    from driver_sim.io.trial_data import load_trial

    figs: list[str] = []
    seen: set[tuple[Any, ...]] = set()
    for r in sorted(rows, key=lambda r: (r['model'], r['speed_mps'] or 0, r['trial_index'] or 0)):
        key = (r['model'], r['speed_mps'])
        if key in seen or len(figs) >= 2 * limit:
            continue
        try:
            data = identification_data_from_trial(
                load_trial(r['bag_path']),
                allow_applied_steer='applied_steer' in (r.get('flags') or ''))
            with warnings.catch_warnings():
                warnings.simplefilter('ignore')
                pred = predict_steer(data, driver_params_of(r), delay_s=r['delay_s'])
        except (DriverSimError, OSError) as err:
            warnings.warn(f'no time history for {r["bag_path"]}: {err}', stacklevel=2)
            continue
        seen.add(key)
        steer = data.steer_wheel_angle_rad
        dist = data.speed_mps * data.sample_period_s * np.arange(steer.size)
        k0 = pred.start_index
        window = slice(k0, min(k0 + int(15.0 / data.sample_period_s), steer.size))
        stem = f"{r['model']}_{r['speed_mps']:g}mps_trial{r['trial_index']}"
        figs.append(save_figure(plotting.plot_prediction(
            dist[window], steer[window], pred.steer_wheel_angle_rad[window],
            label=f"{r['model']} delta' (Xi(upsilon) = {r['xi_upsilon_deg']:.2f} deg)"),
            out / f'history_{stem}.png', f"{r['model']} at {r['speed_mps']:g} m/s "
            f"(Figs 5.7-5.12)"))
        ups = (steer - pred.steer_wheel_angle_rad)[k0:]
        ups = ups[np.isfinite(ups)]
        figs.append(save_figure(plotting.plot_residual_psd(
            ups, data.sample_period_s, json.loads(r['noise_ar_json'] or '[]'),
            json.loads(r['noise_ma_json'] or '[]')), out / f'psd_{stem}.png',
            f"{r['model']} at {r['speed_mps']:g} m/s: residual PSD and H' (Fig 4.13)"))
    return figs


def _controllers(by_model: dict[str, list[dict[str, Any]]], out: Path) -> list[str]:
    from driver_sim import plotting

    figs = []
    speeds = sorted({r['speed_mps'] for rs in by_model.values() for r in rs
                     if r['speed_mps']})
    for speed in speeds:
        gains, labels = [], []
        times = None
        state_lines = []
        for model, rs in sorted(by_model.items()):
            at_speed = [r for r in rs if r['speed_mps'] == speed and r['q_y']]
            if not at_speed:
                continue
            delays = [r['delay_s'] for r in at_speed]
            sel = [r for r in at_speed if r['delay_s'] == max(set(delays), key=delays.count)]
            mean = dict(sel[0])
            for k in ('q_y', 'q_theta', 'nms_freq_hz', 'nms_damping'):
                vals = [r[k] for r in sel if r.get(k) is not None]
                mean[k] = float(np.mean(vals)) if vals else None
            g = driver_gains(driver_params_of(mean), float(speed), warn=False)
            times = g.preview_times_s
            gains.append(g.preview_gains)
            labels.append(f"{model} {{{mean['q_y']:.3g}, {mean['q_theta']:.3g}}}")
            state_lines.append(f'{model}: ' + ', '.join(
                f'k_{n}={v:.3g}' for n, v in zip(g.feedback_names, g.feedback_gains)))
        if times is not None:
            ax = plotting.plot_gains(times, gains, labels)
            ax.text(0.98, 0.02, '\n'.join(state_lines), transform=ax.transAxes, fontsize=6,
                    ha='right', va='bottom', family='monospace')
            figs.append(save_figure(ax, out / f'controllers_{speed:g}mps.png',
                              f'Identified controllers at {speed:g} m/s, mean weights '
                              '(Figs 5.16-5.21)'))
    return figs
