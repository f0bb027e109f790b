# SPDX-License-Identifier: Apache-2.0
"""The path-error hypothesis of speed choice, Odhams (2006) section 2.4 (eqs. 2.6-2.8).

A driver chooses the speed at which a percentile lambda_W of its lateral error fills the
tolerance the lane leaves, (W - W_v)/2. `risk_percentiles` finds lambda_W per width (eq.
2.7), `fit_lateral_error_surface` fits the percentile's surface over radius and speed (eq.
2.6) and `predict_speed_path_error` solves it for the speed (eq. 2.8); `prediction_errors`
compares that prediction with the surface model of eq. 2.3 (Table 2.10).

Symbols: U speed [m/s], R radius [m], W lane width [m], W_v = 2 m vehicle width,
rho_lambda(y_p0) the lambda-th percentile of |lateral error| in a curve [m].
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from driver_sim.core.speed_curves import VEHICLE_WIDTH_M, CurveObservation, curve_column
from driver_sim.core.speed_models import fit_speed_model, least_squares, surface_speed_mps
from driver_sim.errors import ConfigError

__all__ = [
    'fit_lateral_error_surface',
    'predict_speed_path_error',
    'prediction_errors',
    'risk_percentiles',
]

FloatArray = npt.NDArray[np.float64]


def risk_percentiles(curves: Sequence[CurveObservation], *,
                     vehicle_width_m: float = VEHICLE_WIDTH_M) -> dict[float, float]:
    """Eq. 2.7: per width, the percentile of |lateral error| equal to (W - W_v)/2.

    The lateral-error samples of all curves of one width are pooled (Figure 2.23), and
    lambda_W is the fraction of them inside ``(W - W_v)/2``: the percentile at which
    ``rho_lambda(y_p0(W)) = (W - W_v)/2`` exactly (what the thesis's optimisation solves).

    Parameters
    ----------
    curves : sequence of CurveObservation
        With lateral-error samples.
    vehicle_width_m : float, optional
        W_v (2 m).

    Returns
    -------
    dict
        width [m] -> lambda_W in [0, 100] (Figure 2.27: 55 on 2.4 m, 96 on 4.2 m).
    """
    out = {}
    for w in np.unique(np.round([c.width_m for c in curves], 6)):
        err = np.concatenate([np.abs(c.lateral_error_m) for c in curves
                              if np.isclose(c.width_m, w)])
        if err.size:
            out[float(w)] = float(100.0 * np.mean(err <= 0.5 * (w - vehicle_width_m)))
    return out


def fit_lateral_error_surface(curves: Sequence[CurveObservation],
                              percentile: float) -> dict[str, float]:
    """Eq. 2.6: ``rho_lambda(y_p0) = a5 + b5 / R + c5 mu(U_cc) + d5 mu(U_cc) / R``.

    Parameters
    ----------
    curves : sequence of CurveObservation
        At least 4, with lateral-error samples; rho_lambda is taken per curve.
    percentile : float
        lambda in [0, 100].

    Returns
    -------
    dict
        ``a5_m``, ``b5_m2``, ``c5_s``, ``d5_m_s`` and ``r2`` (0.44 for lambda = 95 in
        section 2.4.2).

    Raises
    ------
    ConfigError
        With fewer than 4 curves or lambda outside [0, 100].
    """
    if not 0.0 <= percentile <= 100.0:
        raise ConfigError(f'percentile must be in [0, 100], got {percentile!r}')
    if len(curves) < 4:
        raise ConfigError(f'eq. 2.6 has 4 coefficients; give at least 4 curves, got '
                          f'{len(curves)}')
    R = curve_column(curves, 'radius_m')
    U = curve_column(curves, 'mean_speed_mps')
    rho = np.array([c.lateral_error_percentile_m(percentile) for c in curves])
    X = np.column_stack([np.ones(R.size), 1 / R, U, U / R])
    b, r2 = least_squares(X, rho)
    return {'a5_m': float(b[0]), 'b5_m2': float(b[1]), 'c5_s': float(b[2]),
            'd5_m_s': float(b[3]), 'r2': float('nan') if r2 is None else r2}


def predict_speed_path_error(radius_m: npt.ArrayLike, width_m: npt.ArrayLike,
                             surface: dict[str, float], *,
                             vehicle_width_m: float = VEHICLE_WIDTH_M) -> FloatArray:
    """Eq. 2.8: the speed at which the eq.-2.6 surface reaches the tolerance (W - W_v)/2.

    ``U' = ((W - W_v)/2 - a5 - b5 / R) / (c5 + d5 / R)``

    Parameters
    ----------
    radius_m, width_m : array_like
        R and W of the curves [m].
    surface : dict
        Output of `fit_lateral_error_surface` for the width's percentile lambda_W.
    vehicle_width_m : float, optional
        W_v.

    Returns
    -------
    ndarray
        U'_cc [m/s] (non-finite where the surface does not grow with speed).
    """
    R = np.asarray(radius_m, dtype=float)
    tol = 0.5 * (np.asarray(width_m, dtype=float) - vehicle_width_m)
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.asarray((tol - surface['a5_m'] - surface['b5_m2'] / R)
                          / (surface['c5_s'] + surface['d5_m_s'] / R))


def prediction_errors(curves: Sequence[CurveObservation]) -> dict[str, dict[str, float]]:
    """Table 2.10: mean and standard deviation of U'_cc - mu(U_cc) for both predictions.

    The surface model (eq. 2.3) is fitted to all curves; the 'variable risk' path-error
    model finds lambda_W per width (eq. 2.7), fits eq. 2.6 at each lambda_W to all curves
    and predicts each curve's speed from its width's surface (eq. 2.8).

    Parameters
    ----------
    curves : sequence of CurveObservation
        At least 5, with lateral-error samples.

    Returns
    -------
    dict
        ``{'surface': {'mean_mps', 'std_mps'}, 'path_error': {...}}``; the thesis's subject
        gave 0.00 / 4.31 and -1.14 / 6.10 m/s.
    """
    R = curve_column(curves, 'radius_m')
    W = curve_column(curves, 'width_m')
    U = curve_column(curves, 'mean_speed_mps')
    surf = fit_speed_model(curves, 'surface')[0].coefficients
    pred_surface = surface_speed_mps(R, W, surf)
    pred_path = np.full(R.size, np.nan)
    for w, lam in risk_percentiles(curves).items():
        sel = np.isclose(W, w)
        coef = fit_lateral_error_surface(curves, lam)
        pred_path[sel] = predict_speed_path_error(R[sel], W[sel], coef)
    out = {}
    for name, pred in (('surface', pred_surface), ('path_error', pred_path)):
        err = pred - U
        ok = np.isfinite(err)
        out[name] = {'mean_mps': float(np.mean(err[ok])) if ok.any() else float('nan'),
                     'std_mps': float(np.std(err[ok], ddof=1)) if ok.sum() > 1
                     else float('nan'),
                     'n_curves': int(ok.sum())}
    return out
