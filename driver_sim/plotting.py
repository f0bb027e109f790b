# SPDX-License-Identifier: Apache-2.0
"""Figures of the thesis from results (matplotlib imported lazily; none of this is core).

Each ``plot_*`` draws on `ax` (a new figure when None) and returns the axes; the data come
from the results store rows (dicts) or from core objects. Degrees appear here only.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = [
    'plot_gains',
    'plot_prediction',
    'plot_residual_psd',
    'plot_residual_tests',
    'plot_speed_vs_radius',
    'plot_speed_vs_width',
    'plot_weights_vs_speed',
    'plot_xi_vs_delay',
    'save_speed_choice_figures',
]


def _axes(ax: Any = None) -> Any:
    if ax is not None:
        return ax
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt.figure(figsize=(6.4, 4.2)).add_subplot(111)


def _finish(ax: Any, xlabel: str, ylabel: str) -> Any:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax


def _group(rows: Iterable[dict[str, Any]], key: str, x: str, y: str,
           ) -> dict[Any, dict[float, list[float]]]:
    out: dict[Any, dict[float, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r.get(y) is not None and r.get(x) is not None:
            out[r.get(key)][float(r[x])].append(float(r[y]))
    return out


def _flagged(row: dict[str, Any]) -> bool:
    return row.get('status') == 'flagged' or bool(row.get('flags'))


def _truth(rows: Sequence[dict[str, Any]], name: str) -> float | None:
    """The one true value of `name` the rows share (virtual drivers), else None."""
    import json
    values = set()
    for r in rows:
        truth = json.loads(r['truth_json']) if r.get('truth_json') else {}
        if truth.get('model') in (None, r.get('model')):    # the fitted model's own truth
            values.add(truth.get(name))
    values.discard(None)
    return float(values.pop()) if len(values) == 1 else None


def plot_weights_vs_speed(rows: Sequence[dict[str, Any]], weight: str, *, by: str = 'width_m',
                          ax: Any = None) -> Any:
    """Identified weight vs speed, one colour per `by` (Figs 5.22-5.26).

    Each fit is a point with its own Gauss-Newton standard error as the error bar; the
    line joins the means of the unflagged fits at each speed; flagged fits are grey
    crosses, left out of the means; a virtual driver's true value is a dashed line.

    Parameters
    ----------
    rows : sequence of dict
        Store rows of one model and delay.
    weight : str
        ``'q_y'`` or ``'q_theta'`` (or an NMS parameter).
    by : str, optional
        Column that separates the groups (``width_m``, ``subject``).
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib Axes
    """
    from driver_sim.core.driver_model import parameter_unit
    ax = _axes(ax)
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get(weight) is not None and r.get('speed_mps') is not None:
            groups['-' if r.get(by) in (None, '') else str(r.get(by))].append(r)
    n = len(groups)
    flagged_drawn = False
    for i, (label, rs) in enumerate(sorted(groups.items())):
        dx = 0.25 * (i - (n - 1) / 2.0)          # groups side by side at each speed
        good = [r for r in rs if not _flagged(r)]
        bad = [r for r in rs if _flagged(r)]
        se = [float(r.get(f'se_{weight}') or np.nan) for r in good]
        bars = ax.errorbar([float(r['speed_mps']) + dx for r in good],
                           [float(r[weight]) for r in good],
                           yerr=np.nan_to_num(np.array(se, dtype=float)), fmt='o', ms=3.5,
                           capsize=2, lw=0.8, label=f'{by} = {label} (+- SE)')
        colour = bars[0].get_color()
        speeds = sorted({float(r['speed_mps']) for r in good})
        means = [np.mean([float(r[weight]) for r in good if float(r['speed_mps']) == u])
                 for u in speeds]
        if speeds:
            ax.plot(np.array(speeds) + dx, means, '-', color=colour, alpha=0.6)
        if bad:
            ax.plot([float(r['speed_mps']) + dx for r in bad], [float(r[weight]) for r in bad],
                    'x', color='grey', label=None if flagged_drawn else
                    'flagged fit (not in the means)')
            flagged_drawn = True
    truth = _truth(rows, weight)
    if truth is not None:
        ax.axhline(truth, color='k', ls='--', lw=1.0, label=f'truth {truth:g}')
    unit = parameter_unit(weight)
    return _finish(ax, 'speed U (m/s)', f'identified {weight}' + (f' ({unit})' if unit else ''))


def plot_xi_vs_delay(rows: Sequence[dict[str, Any]], *, chosen_s: float | None = None,
                     ax: Any = None) -> Any:
    """Mean prediction error Xi(upsilon) vs delay tau', one line per speed (Figs 5.2-5.5).

    Flagged fits are left out of the means (their count is in the legend).

    Parameters
    ----------
    rows : sequence of dict
        Store rows of one model (a delay sweep).
    chosen_s : float, optional
        The delay the report chose (a vertical line).
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    good = [r for r in rows if not _flagged(r)]
    for speed, by_delay in sorted(_group(good, 'speed_mps', 'delay_s',
                                         'xi_upsilon_deg').items()):
        d = np.array(sorted(by_delay))
        ax.plot(d, [np.mean(by_delay[v]) for v in d], marker='o', label=f'U = {speed:g} m/s')
    if chosen_s is not None:
        ax.axvline(chosen_s, color='k', ls=':', lw=1.0,
                   label=f"chosen tau' = {chosen_s:g} s (lowest Xi(eps))")
    n_bad = len(rows) - len(good)
    if n_bad:
        ax.plot([], [], ' ', label=f'{n_bad} flagged fits left out')
    return _finish(ax, "delay tau' (s)", 'mean Xi(upsilon) (deg)')


def plot_prediction(distance_m: np.ndarray, steer_rad: np.ndarray, predicted_rad: np.ndarray,
                    *, label: str = "model delta'", ax: Any = None) -> Any:
    """Measured delta and predicted delta' against distance (Figs 5.7-5.12, upper).

    Parameters
    ----------
    distance_m : (n,) ndarray
        Track distance of each sample [m].
    steer_rad, predicted_rad : (n,) ndarray
        delta and delta' [rad] (NaN where there is no prediction).
    label : str, optional
        Legend of the prediction.
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    ax.plot(distance_m, np.rad2deg(steer_rad), 'k', lw=1.2, label='driver delta')
    ax.plot(distance_m, np.rad2deg(predicted_rad), lw=1.0, label=label)
    return _finish(ax, 'track distance S (m)', 'steer angle (deg)')


def plot_residual_tests(diagnostics: Any, *, title: str = '') -> Any:
    """Residual tests as MATLAB's ``resid`` draws them: the ACF of eps at lags 1..L and
    its cross-correlation with each input at -L..L, both with the 99 % bounds.

    Parameters
    ----------
    diagnostics : identification.diagnostics.ResidualDiagnostics
        The tests of one fit or comparison.
    title : str, optional
        Title of the upper axes.

    Returns
    -------
    matplotlib Axes
        The upper (ACF) axes; ``.figure`` holds both.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 6.0))
    d = diagnostics
    lags = np.arange(1, d.max_lag + 1)
    top.vlines(lags, 0.0, d.acf, color='k', lw=1.2)
    top.plot(lags, d.acf, 'ko', ms=3, label='autocorrelation of eps')
    for ax in (top, bottom):
        ax.axhspan(-d.bound_99, d.bound_99, color='tab:blue', alpha=0.15,
                   label=f'99 % bounds (+-{d.bound_99:.3f}, N = {d.n_samples})')
        ax.axhline(0.0, color='k', lw=0.5)
    if title:
        top.set_title(title, fontsize=9)
    _finish(top, 'lag (samples)', 'r_eps(k) (-)')
    for name, r in d.xcorr.items():
        bottom.plot(d.lags, r, lw=1.0, label=name)
    bottom.axvline(0.5, color='grey', lw=0.8, ls=':')
    _finish(bottom, 'lag k (samples; k > 0: eps after the input, tested)',
            'r_eps,u(k) (-)')
    fig.tight_layout()
    return top


def plot_residual_psd(upsilon_rad: np.ndarray, sample_period_s: float, ar: Sequence[float],
                      ma: Sequence[float], *, ax: Any = None) -> Any:
    """PSD of the prediction error and the fitted noise model (Figs 4.13, 5.7-5.12, lower).

    Parameters
    ----------
    upsilon_rad : (n,) ndarray
        Prediction error [rad].
    sample_period_s : float
        T [s].
    ar, ma : sequence of float
        Noise model ``H' = C/A`` coefficients (``1 + c_1 q^-1 ...``).
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib Axes
    """
    from scipy import signal

    ax = _axes(ax)
    ups = np.rad2deg(np.asarray(upsilon_rad))
    f, pxx = signal.welch(ups, fs=1.0 / sample_period_s, nperseg=min(256, ups.size))
    ax.semilogx(f[1:], 10 * np.log10(pxx[1:]), 'x', ms=4, label='PSD of upsilon')
    a = np.r_[1.0, np.asarray(ar, dtype=float)] if len(ar) and ar[0] != 1.0 else \
        np.asarray(ar if len(ar) else [1.0], dtype=float)
    c = np.r_[1.0, np.asarray(ma, dtype=float)] if len(ma) and ma[0] != 1.0 else \
        np.asarray(ma if len(ma) else [1.0], dtype=float)
    w, h = signal.freqz(c, a, worN=f[1:], fs=1.0 / sample_period_s)
    e = signal.lfilter(a, c, ups)
    sigma2 = float(np.var(e[min(40, e.size // 4):]))
    ax.semilogx(w, 10 * np.log10(2.0 * sample_period_s * sigma2 * np.abs(h) ** 2),
                label="noise model H'")
    return _finish(ax, 'frequency (Hz)', 'PSD (dB, 1 = deg^2/Hz)')


def plot_rerun_spectrum(freqs_hz: np.ndarray, recorded_psd: np.ndarray,
                        band_low: np.ndarray, band_high: np.ndarray, *, label: str = '',
                        ax: Any = None) -> Any:
    """The recorded steer spectrum inside the re-drives' band (derived-model validation,
    section 6.3.2; ``offline.rerun``).

    Parameters
    ----------
    freqs_hz : (m,) ndarray
        Welch frequencies [Hz].
    recorded_psd, band_low, band_high : (m,) ndarray
        The recording's PSD and the re-drives' min and max per bin [rad^2/Hz].
    label : str, optional
        Title (fit, verdict).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    k = slice(1, None)                       # no DC on a log axis
    deg2 = np.rad2deg(1.0) ** 2
    ax.fill_between(freqs_hz[k], 10 * np.log10(band_low[k] * deg2),
                    10 * np.log10(band_high[k] * deg2), alpha=0.35, label='re-drives (min-max)')
    ax.semilogx(freqs_hz[k], 10 * np.log10(recorded_psd[k] * deg2), 'k', lw=1.2,
                label='recorded')
    if label:
        ax.set_title(label, fontsize=9)
    return _finish(ax, 'frequency (Hz)', 'steer PSD (dB, 1 = deg^2/Hz)')


def plot_gains(preview_times_s: np.ndarray, preview_gains: Sequence[np.ndarray],
               labels: Sequence[str], *, ax: Any = None) -> Any:
    """Preview gains of identified controllers vs preview time (Figs 5.16, 5.17, 5.19).

    Parameters
    ----------
    preview_times_s : (n_p + 1,) ndarray
        i T.
    preview_gains : sequence of (n_p + 1,) ndarray
        One gain vector per controller [rad/m].
    labels : sequence of str
        Legend entries.
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    for k, lab in zip(preview_gains, labels, strict=True):
        ax.plot(preview_times_s, k, label=lab)
    return _finish(ax, 'preview time (s)', 'k_p (rad/m)')


def _by(curves: Sequence[Any], key: str) -> dict[float, list[Any]]:
    out: dict[float, list[Any]] = defaultdict(list)
    for c in curves:
        out[round(float(getattr(c, key)), 6)].append(c)
    return dict(sorted(out.items()))


def _plot_speed(curves: Sequence[Any], model: str, x: str, ax: Any) -> Any:
    """mu(U_cc) against `x` ('radius_m' or 'width_m'), one series per value of the other,
    with `model`'s fit to each series where it has one."""
    from driver_sim.core.speed_models import SPEED_MODELS, fit_speed_model

    ax = _axes(ax)
    spec = SPEED_MODELS[model]       # too few curves for a fit: the points alone
    fits = {f.group: f for f in fit_speed_model(curves, model, allow_empty=True)}
    other = 'width_m' if x == 'radius_m' else 'radius_m'
    symbol = {'radius_m': 'R', 'width_m': 'W'}
    for value, group in _by(curves, other).items():
        xs = np.array([getattr(c, x) for c in group])
        u = np.array([c.mean_speed_mps for c in group])
        line = ax.plot(xs, u, 'o', label=f'{symbol[other]}={value:g} m')[0]
        fit = fits.get(f'{other}={value:g}')
        if fit is not None:
            grid = np.linspace(xs.min(), xs.max(), 100)
            fixed = np.full_like(grid, value)
            radius, width = (grid, fixed) if x == 'radius_m' else (fixed, grid)
            b = np.array([fit.coefficients[n] for n in spec.names])
            ax.plot(grid, spec.to_speed(b, radius, width, grid * 0.0), '--',
                    color=line.get_color())
    noun = x.removesuffix('_m')
    ax.set_title(f'speed vs {noun}, {model} (eq. {spec.equation})', fontsize=9)
    return _finish(ax, f'{noun} {symbol[x]} [m]', 'speed mu(U_cc) [m/s]')


def plot_speed_vs_radius(curves: Sequence[Any], *, model: str = 'reymond_radius',
                         ax: Any = None) -> Any:
    """Figures 2.9-2.11: mu(U_cc) vs R per width, with a radius model's fit per width."""
    return _plot_speed(curves, model, 'radius_m', ax)


def plot_speed_vs_width(curves: Sequence[Any], *, model: str = 'bottoms',
                        ax: Any = None) -> Any:
    """Figures 2.12-2.15: mu(U_cc) vs W per radius, with a width model's fit per radius."""
    return _plot_speed(curves, model, 'width_m', ax)


def save_speed_choice_figures(curves: Sequence[Any], out_dir: Any) -> list[Any]:
    """Write the speed-vs-radius and speed-vs-width figures of `curves` as PNGs.

    Parameters
    ----------
    curves : sequence of CurveObservation
        From ``analysis.trial_curves``.
    out_dir : str or Path
        Created if missing.

    Returns
    -------
    list of Path
        The files written.
    """
    from pathlib import Path

    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, draw, model in (('speed_vs_radius_reymond.png', plot_speed_vs_radius,
                               'reymond_radius'),
                              ('speed_vs_radius_lct.png', plot_speed_vs_radius, 'lct_radius'),
                              ('speed_vs_width_bottoms.png', plot_speed_vs_width, 'bottoms'),
                              ('speed_vs_width_de_fazio.png', plot_speed_vs_width,
                               'de_fazio')):
        ax = draw(curves, model=model)
        ax.figure.tight_layout()
        ax.figure.savefig(out / name, dpi=110)
        plt.close(ax.figure)
        written.append(out / name)
    return written
