# SPDX-License-Identifier: Apache-2.0
"""Speed-choice models fitted to curve data, Odhams (2006) sections 1.2 and 2.2-2.3.

The models of the literature are fitted to the curve observations (`core.speed_curves`) by
linear least squares, each in the variable it is linear in (the thesis notes that this is
1/U^2 for eq. 2.4 and 1/U for eq. 1.10, not U, so r^2 is that of the regressed variable):

============================  ==========================================  ============
model                         equation                                    thesis table
============================  ==========================================  ============
``surface``                   U = a4 + b4/R + c4 W + d4 W/R  (2.3)        2.1
``reymond_envelope``          Gamma = Gamma_max - dC_max U^2  (1.14-15)   2.2
``reymond_radius``            1/U^2 = dC_max/Gamma_max + 1/(Gamma_max R)  2.3
                              (2.4), per width
``lct_radius``/``lct_width``  U = a7 + R alpha / ((1 + k) T_LC)  (2.5,    2.4, 2.5,
                              1.12-1.13), per width / per radius          2.8, 2.9
``de_fazio``                  U = a2 + b2 W  (1.9), per radius            2.6
``bottoms``                   1/U = a3 + b3 ln(W / (W - W_v))  (1.10-11)  2.7
``felipe_navin``              U = a1 + b1 ln R  (1.6), per width          --
============================  ==========================================  ============

Symbols: U speed [m/s], R radius [m], W lane width [m], W_v = 2 m vehicle width,
Gamma lateral acceleration [m/s^2], dC_max curvature margin [1/m], T_LC time to lane
crossing [s], k = 0.1 the relative radius error of eq. 1.12.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from driver_sim.core.speed_curves import VEHICLE_WIDTH_M, CurveObservation, curve_column
from driver_sim.errors import ConfigError

__all__ = [
    'LCT_RADIUS_ERROR',
    'SPEED_MODELS',
    'SpeedModelFit',
    'TABLE_2_1',
    'fit_speed_model',
    'least_squares',
    'lct_alpha_rad',
    'surface_speed_mps',
]

FloatArray = npt.NDArray[np.float64]

#: Relative radius error k of Reymond's LCT model, eq. 1.12.
LCT_RADIUS_ERROR = 0.1

#: Table 2.1, the least-squares surface of eq. 2.3 for the thesis's subject, in SI:
#: a4 = 3.23e1 m/s, b4 = -2.75e3 m^2/s, c4 = 8.45 1/s, d4 = 2.55e2 m/s (r^2 = 0.81).
TABLE_2_1 = {'a4_mps': 32.3, 'b4_m2ps': -2750.0, 'c4_1ps': 8.45, 'd4_mps': 255.0}


@dataclass(frozen=True, slots=True)
class SpeedModelFit:
    """A least-squares fit of one speed-choice model to one group of curves.

    Attributes
    ----------
    model : str
        Key of `SPEED_MODELS`.
    equation : str
        The thesis equation fitted.
    group : str
        ``'all'``, ``'width_m=2.4'`` or ``'radius_m=66'``: which curves were used.
    coefficients : dict
        Fitted values, SI with units in the names (``gamma_max_mps2``, ``lct_s``, ...).
    r2 : float or None
        Coefficient of determination of the regressed variable; None when the model has no
        offset term (r^2 is undefined then, section 2.2.3.2).
    n_curves : int
        Curves used.
    rms_speed_error_mps : float
        RMS of (predicted - observed) speed over the group, comparable across models.
    """

    model: str
    equation: str
    group: str
    coefficients: dict[str, float]
    r2: float | None
    n_curves: int
    rms_speed_error_mps: float

def surface_speed_mps(radius_m: npt.ArrayLike, width_m: npt.ArrayLike,
                      coefficients: dict[str, float] = TABLE_2_1) -> FloatArray:
    """Eq. 2.3: ``U_cc = a4 + b4 / R + c4 W + d4 W / R``.

    Parameters
    ----------
    radius_m : array_like
        R [m]; ``inf`` for a straight (eq. 2.3 then gives ``a4 + c4 W``).
    width_m : array_like
        W [m].
    coefficients : dict, optional
        ``a4_mps, b4_m2ps, c4_1ps, d4_mps`` (default: Table 2.1).

    Returns
    -------
    ndarray
        Predicted speed [m/s].
    """
    c = np.reciprocal(np.asarray(radius_m, dtype=float))
    w = np.asarray(width_m, dtype=float)
    k = coefficients
    return np.asarray(k['a4_mps'] + k['b4_m2ps'] * c + k['c4_1ps'] * w + k['d4_mps'] * w * c)

def lct_alpha_rad(radius_m: npt.ArrayLike, available_width_m: npt.ArrayLike, *,
                  radius_error: float = LCT_RADIUS_ERROR) -> FloatArray:
    """Eq. 1.13: the angle a vehicle steering with radius ``R - dR`` turns before it leaves.

    The vehicle crosses the centre line on a circle of radius ``R - dR`` tangent to it,
    ``dR = k R / (1 + k)`` (eq. 1.12), and reaches the inner road edge ``R - W_a / 2`` after
    turning alpha about its own centre, where (law of cosines in the triangle of the two
    centres and the vehicle)::

        cos(alpha) = 1 - W_a (4 R - W_a) / (8 dR (R - dR))

    Parameters
    ----------
    radius_m : array_like
        R [m].
    available_width_m : array_like
        W_a [m]: W in Reymond's derivation, ``W - W_v`` in the thesis's use of it (2.2.4.3).
    radius_error : float, optional
        k (0.1).

    Returns
    -------
    ndarray
        alpha [rad]; pi where the tighter circle never reaches the edge.
    """
    R = np.asarray(radius_m, dtype=float)
    wa = np.asarray(available_width_m, dtype=float)
    dR = radius_error * R / (1.0 + radius_error)
    cos_a = 1.0 - wa * (4.0 * R - wa) / (8.0 * dR * (R - dR))
    return np.asarray(np.arccos(np.clip(cos_a, -1.0, 1.0)))

def least_squares(X: FloatArray, y: FloatArray) -> tuple[FloatArray, float | None]:
    """Linear least squares ``y ~ X b``, with r^2 when the first column of X is ones.

    Parameters
    ----------
    X : (n, m) ndarray
        Regressors; a first column of ones is the offset term.
    y : (n,) ndarray
        The regressed variable.

    Returns
    -------
    b : (m,) ndarray
        The coefficients.
    r2 : float or None
        Coefficient of determination of `y`; None without an offset term, or when `y`
        does not vary (r^2 is undefined then, section 2.2.3.2).
    """
    b = np.asarray(np.linalg.lstsq(X, y, rcond=None)[0], dtype=np.float64)
    if not np.allclose(X[:, 0], 1.0):
        return b, None
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    ss_res = float(np.sum((y - X @ b) ** 2))
    # r^2 is undefined when the regressed variable does not vary (e.g. every speed capped)
    varies = ss_tot > 1e-12 * float(np.sum(y ** 2))
    return b, (1.0 - ss_res / ss_tot if varies else None)


@dataclass(frozen=True, slots=True)
class _Model:
    """How to fit one model: regressors, target, and the way back to speed."""

    equation: str
    group_by: str | None                      # 'width_m', 'radius_m' or None
    min_curves: int
    regress: Callable[[FloatArray, FloatArray, FloatArray, FloatArray],
                      tuple[FloatArray, FloatArray]]
    names: tuple[str, ...]
    to_speed: Callable[[FloatArray, FloatArray, FloatArray, FloatArray], FloatArray]
    derived: Callable[[dict[str, float]], dict[str, float]] = lambda c: {}


def _ones(n: int) -> FloatArray:
    return np.ones(n)


def _lct_x(R: FloatArray, W: FloatArray) -> FloatArray:
    return R * lct_alpha_rad(R, W - VEHICLE_WIDTH_M) / (1.0 + LCT_RADIUS_ERROR)


def _lct_model(group_by: str, offset: bool) -> _Model:
    # eq. 2.5: U = a7 + x / T_LC with x = R alpha / (1 + k), W - W_v in alpha (2.2.4.3)
    if offset:
        return _Model(
            equation='2.5', group_by=group_by, min_curves=3,
            regress=lambda R, W, U, G: (np.column_stack([_ones(R.size), _lct_x(R, W)]), U),
            names=('a7_mps', 'inv_lct_1ps'),
            to_speed=lambda b, R, W, G: b[0] + b[1] * _lct_x(R, W),
            derived=lambda c: {'lct_s': 1.0 / c['inv_lct_1ps']})
    return _Model(
        equation='2.5 (a7 = 0)', group_by=group_by, min_curves=2,
        regress=lambda R, W, U, G: (_lct_x(R, W)[:, None], U),
        names=('inv_lct_1ps',),
        to_speed=lambda b, R, W, G: b[0] * _lct_x(R, W),
        derived=lambda c: {'lct_s': 1.0 / c['inv_lct_1ps']})


def _td(W: FloatArray) -> FloatArray:
    """Bottoms' tracking difficulty, eq. 1.11: ln(W / (W - W_v))."""
    return np.log(W / (W - VEHICLE_WIDTH_M))


#: name -> model. Each is linear in its coefficients; see the module docstring.
SPEED_MODELS: dict[str, _Model] = {
    'surface': _Model(
        equation='2.3', group_by=None, min_curves=5,
        regress=lambda R, W, U, G: (np.column_stack([_ones(R.size), 1 / R, W, W / R]), U),
        names=('a4_mps', 'b4_m2ps', 'c4_1ps', 'd4_mps'),
        to_speed=lambda b, R, W, G: b[0] + b[1] / R + b[2] * W + b[3] * W / R),
    'surface_no_interaction': _Model(
        equation='2.3 (d4 = 0)', group_by=None, min_curves=4,
        regress=lambda R, W, U, G: (np.column_stack([_ones(R.size), 1 / R, W]), U),
        names=('a4_mps', 'b4_m2ps', 'c4_1ps'),
        to_speed=lambda b, R, W, G: b[0] + b[1] / R + b[2] * W),
    'reymond_envelope': _Model(
        # eqs. 1.14-1.15 at equality: Gamma = Gamma_max - dC_max U^2. Fitted to the curves
        # themselves (the thesis fits an envelope of the highest Gamma at each speed).
        equation='1.14-1.15', group_by='width_m', min_curves=3,
        regress=lambda R, W, U, G: (np.column_stack([_ones(R.size), -U ** 2]), G),
        names=('gamma_max_mps2', 'delta_c_max_1pm'),
        # back to speed on the curve: U^2 / R = Gamma_max - dC U^2
        to_speed=lambda b, R, W, G: np.sqrt(np.maximum(b[0] / (1 / R + b[1]), 0.0))),
    'reymond_radius': _Model(
        # eq. 2.4: 1/U^2 = dC_max / Gamma_max + (1 / Gamma_max) (1 / R)
        equation='2.4', group_by='width_m', min_curves=3,
        regress=lambda R, W, U, G: (np.column_stack([_ones(R.size), 1 / R]), 1 / U ** 2),
        names=('dc_over_gamma_s2pm2', 'inv_gamma_max_s2pm'),
        to_speed=lambda b, R, W, G: 1 / np.sqrt(np.maximum(b[0] + b[1] / R, 1e-12)),
        derived=lambda c: {'gamma_max_mps2': 1.0 / c['inv_gamma_max_s2pm'],
                           'delta_c_max_1pm': c['dc_over_gamma_s2pm2']
                           / c['inv_gamma_max_s2pm']}),
    'lct_radius': _lct_model('width_m', True),
    'lct_radius_no_offset': _lct_model('width_m', False),
    'lct_width': _lct_model('radius_m', True),
    'lct_width_no_offset': _lct_model('radius_m', False),
    'de_fazio': _Model(
        equation='1.9', group_by='radius_m', min_curves=3,
        regress=lambda R, W, U, G: (np.column_stack([_ones(R.size), W]), U),
        names=('a2_mps', 'b2_1ps'),
        to_speed=lambda b, R, W, G: b[0] + b[1] * W),
    'bottoms': _Model(
        equation='1.10-1.11', group_by='radius_m', min_curves=3,
        regress=lambda R, W, U, G: (np.column_stack([_ones(R.size), _td(W)]), 1 / U),
        names=('a3_spm', 'b3_spm'),
        to_speed=lambda b, R, W, G: 1 / (b[0] + b[1] * _td(W))),
    'felipe_navin': _Model(
        equation='1.6', group_by='width_m', min_curves=3,
        regress=lambda R, W, U, G: (np.column_stack([_ones(R.size), np.log(R)]), U),
        names=('a1_mps', 'b1_mps'),
        to_speed=lambda b, R, W, G: b[0] + b[1] * np.log(R)),
}


def _arrays(curves: Sequence[CurveObservation]) -> tuple[FloatArray, ...]:
    return tuple(curve_column(curves, name)
                 for name in ('radius_m', 'width_m', 'mean_speed_mps', 'lateral_accel_mps2'))


def fit_speed_model(curves: Sequence[CurveObservation], model: str, *,
                    allow_empty: bool = False) -> list[SpeedModelFit]:
    """Fit one model of `SPEED_MODELS` to the curves, per group where the model has groups.

    Parameters
    ----------
    curves : sequence of CurveObservation
        The curves (e.g. the 25 of the chapter-2 experiment).
    model : str
        A key of `SPEED_MODELS`.
    allow_empty : bool, optional
        Return [] instead of raising when no group has enough curves (tables and figures
        that show every model).

    Returns
    -------
    list of SpeedModelFit
        One per width (or radius) for grouped models, sorted by it; one for the others.
        Groups with fewer curves than the model has coefficients are left out.

    Raises
    ------
    ConfigError
        If `model` is unknown, a curve is narrower than the vehicle (eq. 1.11), or (unless
        `allow_empty`) too few curves are given for any group.
    """
    if model not in SPEED_MODELS:
        raise ConfigError(f'unknown speed-choice model {model!r}; valid: '
                          f'{", ".join(SPEED_MODELS)}')
    spec = SPEED_MODELS[model]
    R, W, U, G = _arrays(curves)
    if np.any(W <= VEHICLE_WIDTH_M):
        raise ConfigError(f'lane widths must exceed the vehicle width {VEHICLE_WIDTH_M} m, '
                          f'got {W[W <= VEHICLE_WIDTH_M].tolist()}')
    if spec.group_by is None:
        groups = [('all', np.ones(R.size, dtype=bool))]
    else:
        key = R if spec.group_by == 'radius_m' else W
        groups = [(f'{spec.group_by}={v:g}', np.isclose(key, v))
                  for v in np.unique(np.round(key, 6))]
    fits = []
    for label, sel in groups:
        if int(sel.sum()) < spec.min_curves:
            continue
        X, y = spec.regress(R[sel], W[sel], U[sel], G[sel])
        b, r2 = least_squares(X, y)
        coef = dict(zip(spec.names, (float(v) for v in b)))
        coef.update(spec.derived(coef))
        pred = spec.to_speed(b, R[sel], W[sel], G[sel])
        rms = float(np.sqrt(np.mean((pred - U[sel]) ** 2)))
        fits.append(SpeedModelFit(model, spec.equation, label, coef, r2, int(sel.sum()), rms))
    if not fits and not allow_empty:
        raise ConfigError(f'{model} needs at least {spec.min_curves} curves per '
                          f'{spec.group_by or "fit"}, got {len(curves)} curves in all')
    return fits
