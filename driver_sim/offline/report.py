# SPDX-License-Identifier: Apache-2.0
"""An HTML report of a results store: the figures of thesis chapter 5 (and Table 4.2).

``driver-sim report --store results.sqlite --out DIR`` writes ``DIR/index.html`` and PNG figures:

* identified weights vs speed, by lane width and by subject (Figures 5.22-5.26), at each
  model's delay: the one with the lowest mean Xi(eps) over its unflagged fits (the cost
  the fits minimise), or ``--delay-s``; each fit with its standard error, flagged fits
  marked and left out of the means, the truth of virtual drivers as a line;
* prediction error Xi(upsilon) vs delay tau' per model (Figures 5.2-5.5), for delay sweeps;
* measured delta vs predicted delta' over the whole trial against S along the road, with
  the PSD of the prediction error and the fitted noise model (Figures 4.13, 5.7-5.12), and
  the residual tests (ACF, cross-correlation with the inputs, 99 % bounds), re-predicted
  from the bags;
* the identified controllers' preview and state gains (Figures 5.13-5.21);
* the validation table (docs/validation.md), when given, as a table.
"""

from __future__ import annotations

import html
import json
import warnings
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from driver_sim.core.lqr_preview import driver_gains
from driver_sim.errors import DriverSimError
from driver_sim.io.results_store import ResultsStore
from driver_sim.offline.stored_fit import driver_params_of

__all__ = ['REPORT_SECTIONS', 'choose_delays', 'save_figure', 'write_report']

#: Sections of the report, in order (what its progress counts).
REPORT_SECTIONS = 5


def save_figure(ax: Any, path: Path, title: str) -> str:
    """Title the axes, save its figure to `path` (PNG, 110 dpi), close it; the file name."""
    ax.set_title(title, fontsize=9)
    ax.figure.tight_layout()
    ax.figure.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(ax.figure)
    return path.name


def choose_delays(by_model: dict[str, list[dict[str, Any]]], delay_s: float | None = None,
                  ) -> dict[str, tuple[float, str]]:
    """The delay of each model's figures, and why.

    Parameters
    ----------
    by_model : dict
        Model -> its store rows (no error rows).
    delay_s : float, optional
        Use this delay for every model that has fits at it.

    Returns
    -------
    dict
        Model -> (tau' [s], a sentence on the choice): the delay with the lowest mean
        Xi(eps), the cost the fits minimise, over the trials fitted unflagged at every
        delay (so each delay is scored on the same trials); the sentence lists Xi(eps) and
        Xi(upsilon) of each delay.
    """
    out: dict[str, tuple[float, str]] = {}
    for model, rs in sorted(by_model.items()):
        delays = sorted({float(r['delay_s']) for r in rs if r.get('delay_s') is not None
                         and r.get('delay_mode') != 'search'}) or \
            sorted({float(r['delay_s']) for r in rs if r.get('delay_s') is not None})
        if not delays:
            continue
        if delay_s is not None and any(abs(d - delay_s) < 1e-9 for d in delays):
            out[model] = (float(delay_s), f"tau' = {delay_s:g} s as asked (--delay-s)")
            continue
        if len(delays) == 1:
            out[model] = (delays[0], f"tau' = {delays[0]:g} s, the only delay fitted")
            continue
        # compare the delays on the same trials: those fitted unflagged at every delay
        # one configuration per trial (the same noise order); a searched delay is a trial's
        # own choice, not a delay to compare
        by_trial: dict[Any, dict[float, dict[str, Any]]] = defaultdict(dict)
        for r in rs:
            if r.get('xi_eps_deg') is not None and r.get('delay_mode') != 'search':
                key = (r.get('bag_fingerprint') or r.get('bag_path'), r.get('noise_order'))
                by_trial[key].setdefault(float(r['delay_s']), r)
        common = [t for t in by_trial.values() if len(t) == len(delays)
                  and all(r.get('status') != 'flagged' for r in t.values())]
        basis = 'unflagged at every delay'
        if not common:
            common = [t for t in by_trial.values() if len(t) == len(delays)]
            basis = 'at every delay (all flagged somewhere)'
        if not common:
            d = delays[len(delays) // 2]
            out[model] = (d, f"tau' = {d:g} s: no trial was fitted at every delay")
            continue
        eps = {d: float(np.mean([t[d]['xi_eps_deg'] for t in common])) for d in delays}
        ups = {d: float(np.mean([t[d]['xi_upsilon_deg'] for t in common])) for d in delays}
        best = min(delays, key=lambda d: eps[d])
        out[model] = (best, f"tau' = {best:g} s, the lowest mean Xi(eps) over the "
                            f'{len(common)} trials fitted {basis} (Xi(eps) / Xi(upsilon) '
                            '[deg]: ' + ', '.join(f'{d:g} s: {eps[d]:.3f} / {ups[d]:.3f}'
                                                  for d in delays) + ')')
    return out


def _markdown_tables(text: str) -> str:
    """docs/validation.md as HTML: its pipe tables as tables, other lines as paragraphs."""
    parts: list[str] = []
    rows: list[list[str]] = []

    def flush() -> None:
        if rows:
            head, body = rows[0], [r for r in rows[1:] if not set(''.join(r)) <= set('-: ')]
            parts.append('<table><tr>' + ''.join(f'<th>{html.escape(c)}</th>' for c in head)
                         + '</tr>' + ''.join('<tr>' + ''.join(
                             f'<td>{html.escape(c)}</td>' for c in r) + '</tr>' for r in body)
                         + '</table>')
            rows.clear()

    for line in text.splitlines():
        if line.strip().startswith('|'):
            rows.append([c.strip() for c in line.strip().strip('|').split('|')])
            continue
        flush()
        if line.strip():
            tag = 'h3' if line.startswith('#') else 'p'
            parts.append(f'<{tag}>{html.escape(line.lstrip("# "))}</{tag}>')
    flush()
    return '\n'.join(parts)


def write_report(store_path: str | Path, out_dir: str | Path, *, max_time_histories: int = 6,
                 validation_md: str | Path | None = None,
                 delay_s: float | None = None,
                 progress: Callable[[int], None] | None = None) -> Path:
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
    delay_s : float, optional
        The delay of the weight figures (default: per model, `choose_delays`).
    progress : callable, optional
        ``progress(done)`` after each of the `REPORT_SECTIONS` sections.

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
    chosen = choose_delays(by_model, delay_s)
    figs = []
    notes = []
    for model, rs in sorted(by_model.items()):
        if model not in chosen:
            continue
        d0, why = chosen[model]
        sel = [r for r in rs if abs(float(r['delay_s']) - d0) < 1e-9]
        n_bad = sum(r.get('status') == 'flagged' for r in sel)
        notes.append(f'{model}: {why}; {len(sel)} fits, {n_bad} flagged (marked, not in the '
                     'means).')
        names = ['q_y', 'q_theta'] + [p for p in ('nms_freq_hz', 'nms_damping')
                                      if any(r.get(p) is not None for r in sel)]
        for weight in names:
            for by in ('width_m', 'subject'):
                name = f'weights_{model}_{weight}_by_{by}.png'
                figs.append(save_figure(plotting.plot_weights_vs_speed(sel, weight, by=by),
                                        out / name, f"{model}, tau'={d0:g} s: {weight} vs "
                                        f'speed by {by} (Figs 5.22-5.26)'))
    sections.append(('Identified weights vs speed', figs, ' '.join(notes)))
    if progress is not None:
        progress(len(sections))
    figs = []
    for model, rs in sorted(by_model.items()):
        if len({r['delay_s'] for r in rs}) > 1:
            figs.append(save_figure(
                plotting.plot_xi_vs_delay(rs, chosen_s=chosen.get(model, (None, ''))[0]),
                out / f'xi_vs_delay_{model}.png',
                f"{model}: Xi(upsilon) vs tau' (Figs 5.2-5.5)"))
    sections.append(('Prediction error vs delay', figs,
                     '' if figs else 'No delay sweeps in this store (identify --delays).'))
    if progress is not None:
        progress(len(sections))
    sections.append(('Time histories, noise models and residual tests', _time_histories(
        [r for r in rows if abs(float(r['delay_s']) - chosen.get(r['model'], (r['delay_s'],
                                                                            ''))[0]) < 1e-9],
        out, max_time_histories), 'Each at its model\'s chosen delay, over the whole trial '
        'after the warm-up; flagged fits are named so in the title.'))
    if progress is not None:
        progress(len(sections))
    sections.append(('Identified controllers', _controllers(by_model, out, chosen), ''))
    if progress is not None:
        progress(len(sections))
    table = ''
    if validation_md and Path(validation_md).exists():
        table = _markdown_tables(Path(validation_md).read_text())
    sections.append(('Validation (Table 4.2)', [], table or 'Not included '
                     '(pass --validation docs/validation.md).'))
    if progress is not None:
        progress(len(sections))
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
    from driver_sim.offline.compare import compare_fit

    figs: list[str] = []
    seen: set[tuple[Any, ...]] = set()
    for r in sorted(rows, key=lambda r: (r['model'], r['speed_mps'] or 0, r['trial_index'] or 0)):
        key = (r['model'], r['speed_mps'])
        if key in seen or len(figs) >= 3 * limit:
            continue
        try:
            c = compare_fit(r, r['bag_path'])       # the fit predicted on its own trial
        except (DriverSimError, OSError) as err:
            warnings.warn(f'no time history for {r["bag_path"]}: {err}', stacklevel=2)
            continue
        seen.add(key)
        stem = f"{r['model']}_{r['speed_mps']:g}mps_trial{r['trial_index']}"
        flag = f" [FLAGGED: {r['flags']}]" if r.get('status') == 'flagged' else ''
        head = f"{r['model']} at {r['speed_mps']:g} m/s, tau' = {r['delay_s']:g} s{flag}"
        figs.append(save_figure(plotting.plot_prediction(
            c.distance_m, c.measured_rad, c.predicted_rad,
            label=f"{r['model']} delta' (Xi(upsilon) = {c.xi_upsilon_deg:.2f} deg, VAF "
                  f'{c.vaf_percent:.0f} %)'), out / f'history_{stem}.png',
            f'{head} (Figs 5.7-5.12)'))
        ups = c.measured_rad - c.predicted_rad
        figs.append(save_figure(plotting.plot_residual_psd(
            ups[np.isfinite(ups)], c.sample_period_s, json.loads(r['noise_ar_json'] or '[]'),
            json.loads(r['noise_ma_json'] or '[]')),
            out / f'psd_{stem}.png', f"{head}: residual PSD and H' (Fig 4.13)"))
        figs.append(save_figure(plotting.plot_residual_tests(c.diagnostics),
                                out / f'resid_{stem}.png', f'{head}: residual tests'))
    return figs


def _controllers(by_model: dict[str, list[dict[str, Any]]], out: Path,
                 chosen: dict[str, tuple[float, str]]) -> list[str]:
    from driver_sim import plotting

    figs = []
    speeds = sorted({r['speed_mps'] for rs in by_model.values() for r in rs
                     if r['speed_mps']})
    for speed in speeds:
        gains, labels = [], []
        times = None
        state_lines = []
        for model, rs in sorted(by_model.items()):
            d0 = chosen.get(model, (None, ''))[0]      # the weight figures' delay, unflagged
            sel = [r for r in rs if r['speed_mps'] == speed and r['q_y']
                   and r.get('status') != 'flagged' and d0 is not None
                   and abs(float(r['delay_s']) - d0) < 1e-9]
            if not sel:
                continue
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
