# SPDX-License-Identifier: Apache-2.0
"""Residual analysis of a fit, as a system-identification user reads it (MATLAB's `resid`).

Two tests on the weighted prediction error eps of the cost window (eq. 4.19):

* **whiteness**: the autocorrelation of eps at lags 1..L, against the 99 % bounds
  +-2.576/sqrt(N) of a white sequence of N samples;
* **independence**: the cross-correlation r(k) of eps with the model's inputs at lags
  -L..L, k > 0 meaning eps after the input. The driver's inputs are the preview offsets
  (the road ahead in vehicle coordinates, eq. 3.29) and the vehicle states; in closed loop
  all of them carry past eps through the vehicle, so r(k <= 0) is not zero even for a
  correct model and only k = 1..L is tested: an input that predicts later errors means
  dynamics the model misses. Reported for the preview offset at the vehicle (``y_p0``),
  half way and at the end of the preview (``y_p_mid``, ``y_p_end``), the lateral velocity
  and the yaw rate.

Chance alone puts about 1 % of the lags outside the bounds; a slowly varying input makes
neighbouring lags of r(k) alike, so its excursions come in runs of lags (a correct G_I fit
of the Table 4.2 set-up has r(k) of the yaw rate within about 0.08 at a bound of 0.06).
No verdict is drawn here: the fractions outside the bounds are reported and the figures
(`offline.report`, ``driver-sim compare``) draw r(k) with the bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from driver_sim.errors import ConfigError

__all__ = ['Z_99', 'ResidualDiagnostics', 'autocorrelation', 'cross_correlation',
           'prediction_scores', 'residual_diagnostics', 'window_inputs']

FloatArray = npt.NDArray[np.float64]

#: Two-sided 99 % quantile of the standard normal: the bound is Z_99 / sqrt(N).
Z_99 = 2.5758293035489004
#: Lags examined (MATLAB resid's default: 25).
DEFAULT_LAGS = 25


def autocorrelation(x: npt.ArrayLike, max_lag: int) -> FloatArray:
    """Normalised sample autocorrelation r(k) = sum x_t x_{t+k} / sum x_t^2.

    x is centred first; the biased estimator, as ``resid`` and statsmodels' ``acf``.

    Parameters
    ----------
    x : (n,) array_like
        The signal.
    max_lag : int
        Largest lag, 0 < max_lag < n.

    Returns
    -------
    (max_lag + 1,) ndarray
        r(0) = 1, ..., r(max_lag).
    """
    v = np.asarray(x, dtype=float)
    v = v - v.mean()
    den = float(v @ v)
    if not 0 < max_lag < v.size or den == 0.0:
        raise ConfigError(f'autocorrelation needs 0 < max_lag < {v.size} and a non-constant '
                          f'signal, got max_lag {max_lag}')
    return np.array([float(v[:v.size - k] @ v[k:]) / den for k in range(max_lag + 1)])


def cross_correlation(e: npt.ArrayLike, u: npt.ArrayLike, max_lag: int) -> FloatArray:
    """Normalised cross-correlation r_eu(k) = sum e_{t+k} u_t / sqrt(sum e^2 sum u^2).

    Parameters
    ----------
    e, u : (n,) array_like
        The two signals (centred first).
    max_lag : int
        Largest |k|, 0 < max_lag < n.

    Returns
    -------
    (2 max_lag + 1,) ndarray
        r(k) for k = -max_lag..max_lag; k > 0 means e after u (zeros if one is constant).
    """
    a = np.asarray(e, dtype=float)
    b = np.asarray(u, dtype=float)
    if a.shape != b.shape or not 0 < max_lag < a.size:
        raise ConfigError(f'cross-correlation needs equal lengths and 0 < max_lag < n, got '
                          f'{a.shape}, {b.shape}, max_lag {max_lag}')
    a, b = a - a.mean(), b - b.mean()
    den = float(np.sqrt((a @ a) * (b @ b)))
    if den == 0.0:
        return np.zeros(2 * max_lag + 1)
    n = a.size
    out = []
    for k in range(-max_lag, max_lag + 1):
        out.append(float(a[k:] @ b[:n - k]) if k >= 0 else float(a[:n + k] @ b[-k:]))
    return np.array(out) / den


@dataclass(frozen=True)
class ResidualDiagnostics:
    """The whiteness and independence tests of one fit's eps.

    Attributes
    ----------
    n_samples : int
        N, samples of eps.
    max_lag : int
        L.
    bound_99 : float
        2.576 / sqrt(N).
    acf : tuple of float
        r_eps(k), k = 1..L.
    xcorr : dict
        Input name -> r_eps,u(k), k = -L..L (tested: k = 1..L).
    """

    n_samples: int
    max_lag: int
    bound_99: float
    acf: tuple[float, ...]
    xcorr: dict[str, tuple[float, ...]]

    @property
    def lags(self) -> FloatArray:
        """k = -L..L of `xcorr`."""
        return np.arange(-self.max_lag, self.max_lag + 1, dtype=float)

    @property
    def acf_outside(self) -> float:
        """Fraction of lags 1..L whose autocorrelation is outside the 99 % bounds."""
        return float(np.mean(np.abs(self.acf) > self.bound_99))

    def xcorr_outside(self, name: str) -> float:
        """Fraction of lags k = 1..L of input `name` outside the 99 % bounds."""
        r = np.asarray(self.xcorr[name])[self.max_lag + 1:]
        return float(np.mean(np.abs(r) > self.bound_99))

    def to_dict(self) -> dict[str, object]:
        """Plain data (the results store keeps it as JSON)."""
        return {'n_samples': self.n_samples, 'max_lag': self.max_lag,
                'bound_99': self.bound_99, 'acf': list(self.acf),
                'xcorr': {k: list(v) for k, v in self.xcorr.items()}}

    @classmethod
    def from_dict(cls, d: dict[str, object]) -> ResidualDiagnostics:
        """Inverse of `to_dict`."""
        xc = d['xcorr']
        assert isinstance(xc, dict)
        acf = d['acf']
        assert isinstance(acf, list)
        return cls(int(str(d['n_samples'])), int(str(d['max_lag'])),
                   float(str(d['bound_99'])), tuple(float(v) for v in acf),
                   {str(k): tuple(float(x) for x in v) for k, v in xc.items()})


def window_inputs(preview_offsets_m: FloatArray, lateral_velocity_mps: FloatArray,
                  yaw_rate_radps: FloatArray) -> dict[str, FloatArray]:
    """The inputs tested against eps, over the same samples as eps.

    Parameters
    ----------
    preview_offsets_m : (N, n_p + 1) ndarray
        Preview offsets y_p0..y_pn [m].
    lateral_velocity_mps, yaw_rate_radps : (N,) ndarray
        Vehicle states v [m/s] and omega [rad/s].

    Returns
    -------
    dict
        ``y_p0``, ``y_p_mid``, ``y_p_end``, ``lateral_velocity``, ``yaw_rate``.
    """
    p = np.asarray(preview_offsets_m, dtype=float)
    return {'y_p0': p[:, 0], 'y_p_mid': p[:, p.shape[1] // 2], 'y_p_end': p[:, -1],
            'lateral_velocity': np.asarray(lateral_velocity_mps, dtype=float),
            'yaw_rate': np.asarray(yaw_rate_radps, dtype=float)}


def residual_diagnostics(eps: npt.ArrayLike, inputs: dict[str, FloatArray], *,
                         max_lag: int = DEFAULT_LAGS) -> ResidualDiagnostics:
    """Whiteness and independence of `eps` (see the module docstring).

    Parameters
    ----------
    eps : (N,) array_like
        The weighted prediction error over the cost window [rad].
    inputs : dict
        Name -> (N,) signal over the same samples (`window_inputs`).
    max_lag : int, optional
        L (< N).

    Returns
    -------
    ResidualDiagnostics
        The ACF, the cross-correlations and the 99 % bound.
    """
    e = np.asarray(eps, dtype=float)
    lag = min(int(max_lag), e.size - 1)
    acf = autocorrelation(e, lag)[1:]
    return ResidualDiagnostics(
        int(e.size), lag, Z_99 / float(np.sqrt(e.size)), tuple(float(v) for v in acf),
        {k: tuple(float(x) for x in cross_correlation(e, u, lag)) for k, u in inputs.items()})


def prediction_scores(target: npt.ArrayLike, upsilon: npt.ArrayLike, eps: npt.ArrayLike,
                      ) -> tuple[float, float, float]:
    """Xi(upsilon), Xi(eps) and VAF over one window (a fit's, or a model on another trial).

    Parameters
    ----------
    target : (N,) array_like
        Measured delta over the window [rad].
    upsilon, eps : (N,) array_like
        Prediction error and weighted prediction error [rad].

    Returns
    -------
    xi_upsilon_deg, xi_eps_deg, vaf_percent : float
        RMS of upsilon and of eps [deg], ``100 (1 - var(upsilon) / var(delta))`` [%].
    """
    d, u, e = (np.asarray(v, dtype=float) for v in (target, upsilon, eps))
    var_t = float(np.var(d))
    vaf = float(100.0 * (1.0 - np.var(u) / var_t)) if var_t > 0 else float('nan')
    return (float(np.degrees(np.sqrt(np.mean(u * u)))),
            float(np.degrees(np.sqrt(np.mean(e * e)))), vaf)
