# SPDX-License-Identifier: Apache-2.0
"""Speed-choice models fitted to curve data, Odhams (2006) sections 1.2 and 2.2-2.4.

The chapter-2 analysis reduces each 180-degree curve to one observation (section 2.2): the
mean speed ``mu(U_cc)`` and lateral acceleration ``Gamma_cc`` in its constant-radius part,
with the curve's radius R and lane width W, and the lateral-error samples recorded there.
The models of the literature are then fitted by linear least squares, each in the variable
it is linear in (the thesis notes that this is 1/U^2 for eq. 2.4 and 1/U for eq. 1.10, not
U, so r^2 is that of the regressed variable):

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

The path-error hypothesis of section 2.4.6 is `risk_percentiles` (eq. 2.7: the percentile
of |lateral error| that equals the available tolerance (W - W_v)/2, per width),
`fit_lateral_error_surface` (eq. 2.6) and `predict_speed_path_error` (eq. 2.8), compared
with the surface model by `prediction_errors` (Table 2.10).

Symbols: U speed [m/s], R radius [m], W lane width [m], W_v = 2 m vehicle width,
Gamma lateral acceleration [m/s^2], dC_max curvature margin [1/m], T_LC time to lane
crossing [s], k = 0.1 the relative radius error of eq. 1.12.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from driver_sim.core.road import Road
from driver_sim.errors import ConfigError

__all__ = [
    'CurveObservation',
    'SPEED_MODELS',
    'SpeedModelFit',
    'TABLE_2_1',
    'constant_radius_sections',
    'curve_observations',
    'fit_lateral_error_surface',
    'fit_speed_model',
    'lct_alpha_rad',
    'predict_speed_path_error',
    'prediction_errors',
    'risk_percentiles',
    'surface_speed_mps',
]

FloatArray = npt.NDArray[np.float64]

#: Vehicle width W_v of the lane-departure test [m] (section 2.1.6).
VEHICLE_WIDTH_M = 2.0
#: Relative radius error k of Reymond's LCT model, eq. 1.12.
LCT_RADIUS_ERROR = 0.1

#: Table 2.1, the least-squares surface of eq. 2.3 for the thesis's subject, in SI:
#: a4 = 3.23e1 m/s, b4 = -2.75e3 m^2/s, c4 = 8.45 1/s, d4 = 2.55e2 m/s (r^2 = 0.81).
TABLE_2_1 = {'a4_mps': 32.3, 'b4_m2ps': -2750.0, 'c4_1ps': 8.45, 'd4_mps': 255.0}


@dataclass(frozen=True, slots=True)
class CurveObservation:
    """One curve's constant-radius part as the chapter-2 analysis uses it.

    Attributes
    ----------
    radius_m, width_m : float
        R and W.
    mean_speed_mps : float
        mu(U_cc), the time-mean speed in the constant-radius part.
    lateral_accel_mps2 : float
        Gamma_cc, the modulus of the time-mean lateral acceleration there.
    lateral_error_m : (n,) ndarray
        The lateral-error samples there (signed, positive left).
    s_start_m, s_end_m : float
        Where the constant-radius part is on the road.
    direction : int
        +1 left-hand, -1 right-hand curve.
    """

    radius_m: float
    width_m: float
    mean_speed_mps: float
    lateral_accel_mps2: float
    lateral_error_m: FloatArray = field(repr=False)
    s_start_m: float = 0.0
    s_end_m: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        for name in ('radius_m', 'width_m', 'mean_speed_mps'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f'CurveObservation {name} must be finite and > 0, got '
                                  f'{v!r}; was the curve driven (speed > 0)?')

    def lateral_error_percentile_m(self, percentile: float) -> float:
        """The `percentile` [0, 100] of |lateral error| in this curve [m]."""
        if self.lateral_error_m.size == 0:
            return float('nan')
        return float(np.percentile(np.abs(self.lateral_error_m), percentile))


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


def constant_radius_sections(road: Road, *, min_length_m: float = 20.0,
                             rtol: float = 1e-6) -> list[dict[str, float]]:
    """The constant-radius parts of a road's curves (the 150-degree arcs of section 2.1.7).

    Parameters
    ----------
    road : Road
        Any road; runs of consecutive segments with the same non-zero curvature count.
    min_length_m : float, optional
        Shorter runs are ignored [m] (a transition's short arcs never qualify).
    rtol : float, optional
        Relative curvature tolerance within a run.

    Returns
    -------
    list of dict
        In road order: ``s_start_m``, ``s_end_m``, ``radius_m``, ``width_m``, ``direction``.
    """
    k = road.curvature_1pm
    out: list[dict[str, float]] = []
    i = 0
    while i < k.size:
        j = i
        if k[i] != 0.0:
            while j + 1 < k.size and abs(k[j + 1] - k[i]) <= rtol * abs(k[i]):
                j += 1
        s0, s1 = float(road.s_m[i]), float(road.s_m[j + 1])
        if k[i] != 0.0 and s1 - s0 >= min_length_m:
            out.append({'s_start_m': s0, 's_end_m': s1, 'radius_m': float(1.0 / abs(k[i])),
                        'width_m': float(road.width_m[i]), 'direction': int(np.sign(k[i]))})
        i = j + 1
    return out


def curve_observations(road: Road, s_m: npt.ArrayLike, speed_mps: npt.ArrayLike,
                       lateral_error_m: npt.ArrayLike, *,
                       yaw_rate_radps: npt.ArrayLike | None = None,
                       min_samples: int = 10) -> list[CurveObservation]:
    """Reduce a drive to one `CurveObservation` per constant-radius section (section 2.2).

    Parameters
    ----------
    road : Road
        The road driven.
    s_m, speed_mps, lateral_error_m : (n,) array_like
        Distance along the road of the perpendicular foot, U and lateral error, sampled
        uniformly in time (so plain means are time means).
    yaw_rate_radps : (n,) array_like, optional
        omega; Gamma_cc is then |mean(U omega)| (what the vehicle did; the mean before the
        modulus, so steering noise does not rectify into it), otherwise mean U^2 / R.
    min_samples : int, optional
        Sections driven with fewer samples (not reached) are left out.

    Returns
    -------
    list of CurveObservation
        In road order.

    Raises
    ------
    ConfigError
        If the arrays differ in length.
    """
    s = np.asarray(s_m, dtype=float)
    u = np.asarray(speed_mps, dtype=float)
    e = np.asarray(lateral_error_m, dtype=float)
    r = None if yaw_rate_radps is None else np.asarray(yaw_rate_radps, dtype=float)
    if not (s.shape == u.shape == e.shape and (r is None or r.shape == s.shape)):
        raise ConfigError(f's_m, speed_mps, lateral_error_m (and yaw_rate_radps) must have '
                          f'one shape, got {s.shape}, {u.shape}, {e.shape}')
    out = []
    for sec in constant_radius_sections(road):
        sel = (s >= sec['s_start_m']) & (s < sec['s_end_m'])
        if int(sel.sum()) < min_samples:
            continue
        gamma = (abs(np.mean(u[sel] * r[sel])) if r is not None
                 else np.mean(u[sel] ** 2) / sec['radius_m'])
        out.append(CurveObservation(
            radius_m=sec['radius_m'], width_m=sec['width_m'],
            mean_speed_mps=float(np.mean(u[sel])), lateral_accel_mps2=float(gamma),
            lateral_error_m=e[sel].copy(), s_start_m=sec['s_start_m'],
            s_end_m=sec['s_end_m'], direction=int(sec['direction'])))
    return out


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


def _lstsq(X: FloatArray, y: FloatArray) -> tuple[FloatArray, float | None]:
    """Least squares y ~ X b; r^2 when X has a column of ones (the first)."""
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
    return tuple(np.array([getattr(c, name) for c in curves], dtype=float)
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
        b, r2 = _lstsq(X, y)
        coef = dict(zip(spec.names, (float(v) for v in b)))
        coef.update(spec.derived(coef))
        pred = spec.to_speed(b, R[sel], W[sel], G[sel])
        rms = float(np.sqrt(np.mean((pred - U[sel]) ** 2)))
        fits.append(SpeedModelFit(model, spec.equation, label, coef, r2, int(sel.sum()), rms))
    if not fits and not allow_empty:
        raise ConfigError(f'{model} needs at least {spec.min_curves} curves per '
                          f'{spec.group_by or "fit"}, got {len(curves)} curves in all')
    return fits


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
    R, _, U, _ = _arrays(curves)
    rho = np.array([c.lateral_error_percentile_m(percentile) for c in curves])
    X = np.column_stack([_ones(R.size), 1 / R, U, U / R])
    b, r2 = _lstsq(X, rho)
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
    R, W, U, _ = _arrays(curves)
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
