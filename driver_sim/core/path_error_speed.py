# SPDX-License-Identifier: Apache-2.0
"""Speed chosen from the driver's own predicted path error, and learnt (thesis 2.3, 6.3.4).

Section 2.3's hypothesis (Figure 2.16), made a driver:

1. On approach to each curve the driver assesses its curvature kappa and width W; the
   path error it may allow is the tolerance the lane leaves, ``(W - W_v)/2`` (section
   2.1.6's buzzer rule).
2. It predicts its path error ``rho_lambda(|y_p0|)`` at each speed U from *experience*:
   a surface over speed and curvature (Figure 2.17) that starts from a stated prior and
   is updated after every curve with the error achieved (Figure 2.18), old experience
   fading with a forgetting factor (section 2.3, last paragraph).
3. It picks the speed:

   ``'cost'``
       minimising ``J = W1 rho_lambda / ((W - W_v)/2) + W2 Gamma + W3 / U`` over the
       speeds whose steering loop is stable, Gamma = U^2 |kappa|. The thesis writes
       ``J = W1 rho_95(y_p0) + W2 Gamma + W3 / U`` (Figure 2.16) and brings the width in
       "through the road width constraint"; here the path error is taken relative to the
       tolerance, so W1 is dimensionless and a wider lane allows a higher speed.
   ``'variable_risk'``
       the highest stable speed at which the predicted rho_lambda stays inside the
       tolerance (section 2.4's "variable risk" reading, eq. 2.7 with lambda fixed).

4. After the curve's constant-radius part it takes rho_lambda of the |y_p0| it saw there
   (its own perception of its lateral error, the preview's nearest offset) at the mean
   speed it drove, and updates its experience.

**Experience** is a correction of the prior in log space, fitted by exponentially
forgotten ridge regression (recursive least squares with a prior)::

    rho_hat(U, kappa) = rho_prior(U, kappa) exp(phi(U, kappa) . c),
    phi = [1, U / 20 m/s, 100 m |kappa|]
    c = argmin  sum_j f^(n - j) (log(rho_j / rho_prior(U_j, kappa_j)) - phi_j . c)^2
                + n_0 |c|^2

with f the forgetting factor and n_0 the prior's weight in curves. The prior is the
driver's analytic prediction (`core.predicted_path_error`) scaled by ``prior_scale``
(2: a driver that expects twice the error it makes, and learns to go faster), or
``'uninformed'``: the same error ``prior_error_m`` at every speed and curvature.

The steering gains, the pedals, the braking envelope and the stability cap are those of
`speed_control.FreeSpeedDriver`; only the allowed speed in each curve comes from here.
Straights are driven at the cap (``max_speed_mps``, lowered to the stable limit).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.lqr_preview import DriverGains
from driver_sim.core.param_meta import check_fields, param
from driver_sim.core.predicted_path_error import PathErrorPredictor
from driver_sim.core.road import Road
from driver_sim.core.speed_curves import VEHICLE_WIDTH_M, constant_radius_sections
from driver_sim.core.vehicle_model import VehicleParams
from driver_sim.errors import ConfigError, DriverSimWarning

__all__ = [
    'CHOICE_STRATEGIES',
    'EXPERIENCE_PRIORS',
    'CurveChoice',
    'PathErrorChoiceParams',
    'PathErrorExperience',
    'PathErrorSpeedChooser',
    'WeightFit',
    'choose_speed',
    'cost_of_speed',
    'curve_extent',
    'curve_extents',
    'fit_choice_weights',
]

FloatArray = npt.NDArray[np.float64]

CHOICE_STRATEGIES = ('cost', 'variable_risk')
EXPERIENCE_PRIORS = ('analytic', 'uninformed')

#: Scales of the experience features (phi above): speed and curvature of order one.
_U_SCALE_MPS, _K_SCALE_M = 20.0, 100.0


@dataclass(frozen=True, slots=True)
class PathErrorChoiceParams:
    """How a path-error driver chooses its speed (module docstring).

    Parameters
    ----------
    strategy : {'cost', 'variable_risk'}
        Minimise J, or the fastest speed whose predicted error fits the lane.
    w_path_error, w_lateral_accel, w_time : float
        W1 [-], W2 [s^2/m], W3 [m/s] of J.
    risk_percentile : float
        lambda of rho_lambda(|y_p0|) [%].
    prior : {'analytic', 'uninformed'}
        The experience's prior.
    prior_scale : float
        Analytic prior: the prediction times this.
    prior_error_m : float
        Uninformed prior: the error expected everywhere [m].
    prior_curves : float
        n_0, the prior's weight in curves of experience.
    forgetting_factor : float
        f, in (0, 1].
    min_speed_mps : float
        Lowest candidate speed [m/s].
    experience_file : str
        JSON file of the experience ('' for none).

    Raises
    ------
    ConfigError
        On a value outside its declared range or choices, or weights that make every
        speed equally good.
    """

    strategy: str = param('cost', unit='', doc='cost (minimise J) or variable_risk (fastest '
                          'speed whose predicted error fits the lane)',
                          choices=CHOICE_STRATEGIES)
    w_path_error: float = param(1.0, unit='-', doc='W1, weight of rho_lambda relative to '
                                'the lane tolerance (W - W_v)/2', range=(0.0, 1e6))
    w_lateral_accel: float = param(0.07, unit='s^2/m', doc='W2, weight of the lateral '
                                   'acceleration U^2 |kappa|', range=(0.0, 1e6))
    w_time: float = param(160.0, unit='m/s', doc='W3, weight of 1/U (travel time)',
                          range=(0.0, 1e6))
    risk_percentile: float = param(95.0, unit='%', doc='lambda of the path error '
                                   'rho_lambda(|y_p0|)', range=(1.0, 99.9))
    prior: str = param('analytic', unit='', doc='experience prior: analytic (the driver\'s '
                       'own predicted error x prior_scale) or uninformed (prior_error_m '
                       'everywhere)', choices=EXPERIENCE_PRIORS)
    prior_scale: float = param(1.0, unit='-', doc='analytic prior: predicted error x this',
                               range=(0.01, 100.0))
    prior_error_m: float = param(0.5, unit='m', doc='uninformed prior: the error expected '
                                 'at every speed', range=(0.001, 100.0))
    prior_curves: float = param(10.0, unit='curves', doc='weight of the prior, in curves '
                                'of experience', range=(0.001, 1e6))
    forgetting_factor: float = param(0.95, unit='-', doc='f: each new curve multiplies the '
                                     'weight of the older ones by f', range=(0.01, 1.0))
    min_speed_mps: float = param(5.0, unit='m/s', doc='lowest speed considered (the '
                                 'lowest steering design band is 5 m/s)', range=(5.0, 100.0))
    experience_file: str = param('', unit='', doc='JSON file the experience is read from '
                                 'at start and written to after every curve; empty: none')

    def __post_init__(self) -> None:
        check_fields(self, 'speed_choice.')      # the ranges and choices declared above
        if self.strategy == 'cost':
            if self.w_time == 0.0:
                raise ConfigError('speed_choice.w_time (W3) is 0: nothing rewards speed, so '
                                  'the slowest speed always wins; give W3 > 0 or use '
                                  'strategy variable_risk')
            if self.w_path_error == 0.0 and self.w_lateral_accel == 0.0:
                raise ConfigError('speed_choice.w_path_error (W1) and w_lateral_accel (W2) '
                                  'are both 0: no curve costs anything, so the fastest speed '
                                  'always wins; give W1 or W2 > 0')

    def prior_record(self) -> dict[str, Any]:
        """What an experience was learnt against (kept in its file: `PathErrorExperience`)."""
        return {'prior': self.prior, 'prior_scale': self.prior_scale,
                'prior_error_m': self.prior_error_m, 'risk_percentile': self.risk_percentile}


def _features(speed_mps: npt.ArrayLike, curvature_1pm: float) -> FloatArray:
    u = np.atleast_1d(np.asarray(speed_mps, dtype=float))
    return np.column_stack([np.ones(u.size), u / _U_SCALE_MPS,
                            np.full(u.size, _K_SCALE_M * abs(float(curvature_1pm)))])


@dataclass
class PathErrorExperience:
    """The driver's experience of its path error (module docstring, Figure 2.18).

    Attributes
    ----------
    prior_curves : float
        n_0, the ridge weight of the prior.
    forgetting_factor : float
        f.
    speeds_mps, curvatures_1pm, errors_m, weights : list of float
        The curves driven: mean speed, |kappa|, rho_lambda achieved, current weight.
    log_prior_ratio : list of float
        ``log(rho / rho_prior)`` of each curve (the regression's targets).
    prior : dict
        What the ratios are relative to (`PathErrorChoiceParams.prior_record`); a file
        learnt against another prior is refused rather than misapplied.
    """

    prior_curves: float
    forgetting_factor: float
    speeds_mps: list[float] = field(default_factory=list)
    curvatures_1pm: list[float] = field(default_factory=list)
    errors_m: list[float] = field(default_factory=list)
    weights: list[float] = field(default_factory=list)
    log_prior_ratio: list[float] = field(default_factory=list)
    prior: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def for_choice(cls, choice: PathErrorChoiceParams) -> PathErrorExperience:
        """No experience yet, learning as `choice` says."""
        return cls(choice.prior_curves, choice.forgetting_factor, prior=choice.prior_record())

    @property
    def curves(self) -> int:
        """How many curves have been learnt from."""
        return len(self.errors_m)

    def correction(self) -> FloatArray:
        """c of the module docstring (zeros before any curve)."""
        if not self.errors_m:
            return np.zeros(3)
        X = np.vstack([_features(u, k) for u, k in zip(self.speeds_mps, self.curvatures_1pm)])
        w = np.asarray(self.weights)
        d = np.asarray(self.log_prior_ratio)
        lhs = X.T @ (w[:, None] * X) + self.prior_curves * np.eye(3)
        return np.asarray(np.linalg.solve(lhs, X.T @ (w * d)))

    def learn(self, speed_mps: float, curvature_1pm: float, error_m: float,
              prior_error_m: float) -> None:
        """Add one curve: its mean speed, curvature, rho_lambda achieved and the prior's
        prediction there; older curves' weights are multiplied by f."""
        if not (np.isfinite(error_m) and error_m > 0.0 and np.isfinite(prior_error_m)
                and prior_error_m > 0.0):
            return   # a curve driven without error (no noise) has nothing to teach
        self.weights = [w * self.forgetting_factor for w in self.weights]
        self.speeds_mps.append(float(speed_mps))
        self.curvatures_1pm.append(abs(float(curvature_1pm)))
        self.errors_m.append(float(error_m))
        self.weights.append(1.0)
        self.log_prior_ratio.append(math.log(error_m / prior_error_m))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (prior_curves and forgetting_factor are the learning's settings, not
        experience: a file keeps them for the record, `load` takes the driver's)."""
        return {'prior': self.prior, 'prior_curves': self.prior_curves,
                'forgetting_factor': self.forgetting_factor, 'speeds_mps': self.speeds_mps,
                'curvatures_1pm': self.curvatures_1pm, 'errors_m': self.errors_m,
                'weights': self.weights, 'log_prior_ratio': self.log_prior_ratio}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, source: str = 'experience') -> PathErrorExperience:
        """The inverse of `to_dict`; ConfigError naming `source` on a malformed mapping."""
        hint = 'delete it to start from the prior'
        lists = ('speeds_mps', 'curvatures_1pm', 'errors_m', 'weights', 'log_prior_ratio')
        try:
            columns = {k: [float(v) for v in d[k]] for k in lists}
            out = cls(float(d['prior_curves']), float(d['forgetting_factor']),
                      prior=dict(d['prior']), **columns)
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f'{source}: not a path-error experience ({exc!r}); '
                              f'{hint}') from None
        if len({len(getattr(out, k)) for k in lists}) != 1:
            raise ConfigError(f'{source}: the experience lists differ in length; {hint}')
        values = np.array([v for k in lists for v in getattr(out, k)])
        if (not np.all(np.isfinite(values)) or min(out.speeds_mps, default=1.0) <= 0.0
                or min(out.errors_m, default=1.0) <= 0.0
                or not all(0.0 < w <= 1.0 for w in out.weights)):
            raise ConfigError(f'{source}: the experience holds non-finite, non-positive or '
                              f'out-of-range values; {hint}')
        return out

    def save(self, path: str) -> None:
        """Write atomically (a temporary file renamed), so a killed run leaves the old one."""
        import os
        tmp = f'{path}.tmp'
        with open(tmp, 'w', encoding='utf-8') as f:
            json.dump(self.to_dict(), f)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str, choice: PathErrorChoiceParams | None = None) -> PathErrorExperience:
        """Read a file `save` wrote; with `choice`, refuse one learnt against another prior
        and learn on with `choice`'s prior_curves and forgetting_factor."""
        try:
            with open(path, encoding='utf-8') as f:
                data = json.load(f)
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ConfigError(f'cannot read the experience file {path}: {exc}; delete it to '
                              'start from the prior') from None
        if not isinstance(data, Mapping):
            raise ConfigError(f'{path}: not a path-error experience; delete it to start from '
                              'the prior')
        out = cls.from_dict(data, source=path)
        if choice is not None:
            want = choice.prior_record()
            diff = sorted(k for k in want if out.prior.get(k) != want[k])
            if diff:
                was = ', '.join(f'{k} {out.prior.get(k)!r}' for k in diff)
                now = ', '.join(f'{k} {want[k]!r}' for k in diff)
                raise ConfigError(f'{path} was learnt against another prior ({was}; this '
                                  f'driver: {now}); give speed_choice.experience_file a new '
                                  'file, or delete this one')
            out.prior_curves, out.forgetting_factor = choice.prior_curves, choice.forgetting_factor
        return out

    @classmethod
    def open_file(cls, path: str, choice: PathErrorChoiceParams) -> PathErrorExperience:
        """The experience of `path` (new if absent), written back at once: a file that
        cannot be written fails here, at start-up, naming the key, not after a curve."""
        import os
        exp = cls.load(path, choice) if os.path.exists(path) else cls.for_choice(choice)
        try:
            exp.save(path)
        except OSError as exc:
            raise ConfigError(f'speed_choice.experience_file {path!r} cannot be written: '
                              f'{exc.strerror or exc}; give a file in a writable directory, '
                              "or '' for none") from None
        return exp


@dataclass(frozen=True, slots=True)
class CurveChoice:
    """One speed decision.

    Attributes
    ----------
    speed_mps : float
        The speed chosen [m/s].
    predicted_error_m : float
        rho_hat there [m].
    tolerance_m : float
        (W - W_v)/2 [m].
    cost : float
        J there (nan for variable_risk).
    feasible : bool
        False when no considered speed kept the predicted error inside the lane
        (variable_risk: the slowest speed is taken, and a warning says so).
    """

    speed_mps: float
    predicted_error_m: float
    tolerance_m: float
    cost: float
    feasible: bool


def choose_speed(speeds_mps: FloatArray, predicted_error_m: FloatArray, curvature_1pm: float,
                 width_m: float, choice: PathErrorChoiceParams, *,
                 vehicle_width_m: float = VEHICLE_WIDTH_M) -> CurveChoice:
    """Step 3 of the module docstring on a grid of candidate speeds.

    Parameters
    ----------
    speeds_mps : (m,) ndarray
        Candidate speeds, increasing (all with a stable steering loop).
    predicted_error_m : (m,) ndarray
        rho_hat at each (inf where no prediction).
    curvature_1pm, width_m : float
        The curve.
    choice : PathErrorChoiceParams
        Strategy and weights.
    vehicle_width_m : float, optional
        W_v.

    Returns
    -------
    CurveChoice
        The decision; ties go to the lower speed.

    Raises
    ------
    ConfigError
        If the lane is no wider than the vehicle, or no speed is given.
    """
    tol = 0.5 * (float(width_m) - vehicle_width_m)
    if not tol > 0.0:
        raise ConfigError(f'a lane of {width_m} m leaves no room for a {vehicle_width_m} m '
                          'vehicle: the path-error speed choice needs W > W_v')
    u = np.asarray(speeds_mps, dtype=float)
    rho = np.asarray(predicted_error_m, dtype=float)
    if u.size == 0:
        raise ConfigError('no candidate speed to choose from')
    if choice.strategy == 'variable_risk':
        ok = np.flatnonzero(rho <= tol)
        if not ok.size:
            return CurveChoice(float(u[0]), float(rho[0]), tol, math.nan, False)
        i = int(ok[-1])
        speed = float(u[i])
        if i + 1 < u.size and np.isfinite(rho[i + 1]) and rho[i + 1] > rho[i]:
            # where the predicted error crosses the tolerance, between two candidates
            speed += float((tol - rho[i]) / (rho[i + 1] - rho[i]) * (u[i + 1] - u[i]))
        return CurveChoice(speed, tol if speed != u[i] else float(rho[i]), tol, math.nan, True)
    J = cost_of_speed(u, rho, curvature_1pm, tol, choice)
    i = int(np.argmin(J))
    speed = float(u[i])
    if 0 < i < u.size - 1 and np.all(np.isfinite(J[i - 1:i + 2])):
        # the parabola through the three candidates around the least (uniform spacing)
        den = J[i - 1] - 2.0 * J[i] + J[i + 1]
        if den > 0.0:
            speed += float(0.5 * (J[i - 1] - J[i + 1]) / den * (u[i + 1] - u[i]))
    pred = float(np.interp(speed, u, rho))
    cost = float(cost_of_speed(np.array([speed]), np.array([pred]), curvature_1pm, tol,
                               choice)[0])
    return CurveChoice(speed, pred, tol, cost, pred <= tol)


def cost_of_speed(speeds_mps: FloatArray, predicted_error_m: FloatArray, curvature_1pm: float,
                  tolerance_m: float, choice: PathErrorChoiceParams) -> FloatArray:
    """``J = W1 rho / tol + W2 U^2 |kappa| + W3 / U`` at each speed.

    Parameters
    ----------
    speeds_mps, predicted_error_m : ndarray
        U and rho_hat at each candidate.
    curvature_1pm, tolerance_m : float
        kappa and (W - W_v)/2.
    choice : PathErrorChoiceParams
        The weights.

    Returns
    -------
    ndarray
        J (inf where rho is not finite).
    """
    u = np.asarray(speeds_mps, dtype=float)
    with np.errstate(invalid='ignore'):
        J = (choice.w_path_error * np.asarray(predicted_error_m) / tolerance_m
             + choice.w_lateral_accel * u * u * abs(float(curvature_1pm))
             + choice.w_time / u)
    return np.asarray(np.where(np.isfinite(J), J, np.inf))


def curve_extents(road: Road, sections: Sequence[Mapping[str, float]]
                  ) -> list[tuple[float, float]]:
    """`curve_extent` of each section, consecutive arcs of one direction (a compound
    curve) split where the first arc ends, so each keeps its own speed.

    Parameters
    ----------
    road : Road
        The road.
    sections : sequence of dict
        `speed_curves.constant_radius_sections` of it.

    Returns
    -------
    list of (float, float)
        ``(s_from_m, s_to_m)`` per section.
    """
    out = [curve_extent(road, sec) for sec in sections]
    for i in range(len(out) - 1):
        if out[i][1] > out[i + 1][0]:      # overlapping: the same run of curvature
            cut = float(sections[i]['s_end_m'])
            out[i] = (out[i][0], cut)
            out[i + 1] = (cut, out[i + 1][1])
    return out


#: Curvature below this counts as straight when checking a road's curves are all arcs [1/m].
STRAIGHT_CURVATURE_1PM = 1e-4


def _check_curves_covered(road: Road, extents: Sequence[tuple[float, float]]) -> None:
    """Refuse a road with curvature outside every curve the driver can assess."""
    k = np.abs(road.curvature_1pm)
    mid = 0.5 * (road.s_m[:-1] + road.s_m[1:])
    inside = np.zeros(k.size, dtype=bool)
    for a, b in extents:
        inside |= (mid >= a) & (mid <= b)
    loose = (k > STRAIGHT_CURVATURE_1PM) & ~inside
    if np.any(loose):
        i = int(np.argmax(np.where(loose, k, 0.0)))
        raise ConfigError(f'the path-error speed choice assesses curves of constant radius '
                          f'(at least 20 m of arc, e.g. kind chapter2 or curve_180), but this '
                          f'road curves at S = {mid[i]:.0f} m (R = {1.0 / k[i]:.0f} m) outside '
                          'any; use speed_choice.model regression on such a road')


def curve_extent(road: Road, section: Mapping[str, float]) -> tuple[float, float]:
    """The whole curve around a constant-radius section: the run of road segments whose
    curvature has the section's sign (the transitions of section 2.1.7 included).

    Parameters
    ----------
    road : Road
        The road.
    section : dict
        One of its `speed_curves.constant_radius_sections`.

    Returns
    -------
    tuple of float
        ``(s_from_m, s_to_m)`` [m].
    """
    k = road.curvature_1pm
    sign = np.sign(section['direction'])
    i = int(np.searchsorted(road.s_m, section['s_start_m'], side='right')) - 1
    j = int(np.searchsorted(road.s_m, section['s_end_m'], side='left')) - 1
    i, j = max(i, 0), min(max(j, i), k.size - 1)
    while i > 0 and np.sign(k[i - 1]) == sign:
        i -= 1
    while j + 1 < k.size and np.sign(k[j + 1]) == sign:
        j += 1
    return float(road.s_m[i]), float(road.s_m[j + 1])


class PathErrorSpeedChooser:
    """The allowed speed of every curve of a road, chosen and learnt as the module says.

    Parameters
    ----------
    params : VirtualDriverParams
        The steering driver (its noise sets its path error).
    choice : PathErrorChoiceParams
        Strategy, weights, prior and forgetting.
    road : Road
        The road; its curves are its constant-radius sections (`speed_curves`).
    vehicle : VehicleParams
        The vehicle.
    gains_for : callable
        ``(design speed, lane width) -> DriverGains`` (the free-speed driver's cached
        designs; the width matters with a section-5.5 width schedule).
    speeds_mps : (m,) array_like
        The candidate speeds: the stable design bands.
    experience : PathErrorExperience, optional
        Carried over from earlier curves, trials or sessions (updated in place);
        default: a new one with the prior only.
    vehicle_width_m : float, optional
        W_v.
    """

    def __init__(self, params: VirtualDriverParams, choice: PathErrorChoiceParams,
                 road: Road, vehicle: VehicleParams, *,
                 gains_for: Callable[[float, float], DriverGains],
                 speeds_mps: npt.ArrayLike,
                 experience: PathErrorExperience | None = None,
                 vehicle_width_m: float = VEHICLE_WIDTH_M) -> None:
        self.choice = choice
        self.vehicle_width_m = vehicle_width_m
        self._params, self._vehicle, self._gains_for = params, vehicle, gains_for
        self._predictors: dict[float, PathErrorPredictor] = {}
        self.speeds_mps = np.asarray(speeds_mps, dtype=float)
        self.speeds_mps = self.speeds_mps[self.speeds_mps >= choice.min_speed_mps]
        if self.speeds_mps.size == 0:
            raise ConfigError(f'no stable speed at or above speed_choice.min_speed_mps = '
                              f'{choice.min_speed_mps} m/s; lower it, or the weights or delay')
        self.experience = experience or PathErrorExperience.for_choice(choice)
        self.sections = constant_radius_sections(road)
        self.extents = curve_extents(road, self.sections)
        _check_curves_covered(road, self.extents)
        for sec in self.sections:
            if sec['width_m'] <= vehicle_width_m:
                raise ConfigError(f'the curve at S = {sec["s_start_m"]:.0f} m has a '
                                  f'{sec["width_m"]} m lane, no wider than the '
                                  f'{vehicle_width_m} m vehicle; the path-error speed '
                                  'choice needs W > W_v')
        self.choices: list[CurveChoice | None] = [None] * len(self.sections)
        self._next = 0                      # the next section not yet passed
        self._seen: list[float] = []        # |y_p0| inside the current section
        self._speeds: list[float] = []
        self.decide(0)

    def predictor(self, width_m: float) -> PathErrorPredictor:
        """The analytic prediction of the driver as it steers on a lane of `width_m`."""
        w = float(width_m)
        if w not in self._predictors:
            self._predictors[w] = PathErrorPredictor(   # held: as the free-speed driver
                self._params, vehicle=self._vehicle, nms_coupling='held',
                gains_for=lambda u: self._gains_for(u, w))
        return self._predictors[w]

    def prior_error_m(self, speed_mps: npt.ArrayLike, curvature_1pm: float,
                      width_m: float) -> FloatArray:
        """rho_prior at each speed on a curve of `curvature_1pm`, lane `width_m`."""
        u = np.atleast_1d(np.asarray(speed_mps, dtype=float))
        if self.choice.prior == 'uninformed':
            return np.full(u.size, self.choice.prior_error_m)
        return self.choice.prior_scale * self.predictor(width_m).percentile_grid(
            u, curvature_1pm, self.choice.risk_percentile)

    def predicted_error_m(self, speed_mps: npt.ArrayLike, curvature_1pm: float,
                          width_m: float) -> FloatArray:
        """rho_hat: the prior corrected by experience."""
        c = self.experience.correction()
        prior = self.prior_error_m(speed_mps, curvature_1pm, width_m)
        with np.errstate(over='ignore', invalid='ignore'):
            return np.asarray(prior * np.exp(_features(speed_mps, curvature_1pm) @ c))

    def decide(self, first: int) -> None:
        """(Re-)choose the speed of every curve from `first` on with today's experience."""
        for i in range(first, len(self.sections)):
            sec = self.sections[i]
            k = sec['direction'] / sec['radius_m']
            rho = self.predicted_error_m(self.speeds_mps, k, sec['width_m'])
            made = choose_speed(self.speeds_mps, rho, k, sec['width_m'], self.choice,
                                vehicle_width_m=self.vehicle_width_m)
            if not made.feasible and i == first and self.choice.strategy == 'variable_risk':
                warnings.warn(f'curve at S = {sec["s_start_m"]:.0f} m (R = '
                              f'{sec["radius_m"]:.0f} m, W = {sec["width_m"]} m): no stable '
                              f'speed from {self.speeds_mps[0]:g} m/s keeps the predicted '
                              f'rho_{self.choice.risk_percentile:g} inside '
                              f'{made.tolerance_m:.2f} m; it is driven at '
                              f'{made.speed_mps:g} m/s', DriverSimWarning, stacklevel=2)
            self.choices[i] = made

    def curve_speeds(self) -> list[tuple[float, float, float]]:
        """``(s_from_m, s_to_m, speed_mps)`` of each curve as now chosen, over the whole
        curve: its constant-radius part and the transitions beside it."""
        out = []
        for (a, b), ch in zip(self.extents, self.choices):
            assert ch is not None
            out.append((a, b, ch.speed_mps))
        return out

    def observe(self, s_p0_m: float, y_p0_m: float, speed_mps: float) -> bool:
        """One driver instant; returns True when a curve was just learnt (speeds changed).

        Parameters
        ----------
        s_p0_m : float
            Where the vehicle is on the road [m].
        y_p0_m : float
            The preview's nearest offset: the lateral error the driver sees [m].
        speed_mps : float
            U [m/s].
        """
        if self._next >= len(self.sections):
            return False
        sec = self.sections[self._next]
        if s_p0_m < sec['s_start_m']:
            return False
        if s_p0_m < sec['s_end_m']:
            self._seen.append(abs(float(y_p0_m)))
            self._speeds.append(float(speed_mps))
            return False
        self._learn(sec)
        self._next += 1
        while self._next < len(self.sections) and s_p0_m >= self.sections[self._next]['s_end_m']:
            self._next += 1   # sections jumped over (a run started inside them) teach nothing
        self.decide(self._next)
        return True

    def _learn(self, sec: Mapping[str, float]) -> None:
        seen, speeds = self._seen, self._speeds
        self._seen, self._speeds = [], []
        if len(seen) < 10:
            return
        u = float(np.mean(speeds))
        k = sec['direction'] / sec['radius_m']
        err = float(np.percentile(seen, self.choice.risk_percentile))
        grid = self.speeds_mps   # the prior at the design bands, interpolated
        prior = (float(np.interp(u, grid, self.prior_error_m(grid, k, sec['width_m'])))
                 if u > 0.0 else math.nan)
        self.experience.learn(u, k, err, prior)
        if self.choice.experience_file:
            try:
                self.experience.save(self.choice.experience_file)
            except OSError as exc:   # checked writable at start; never stop a trial for it
                warnings.warn(f'could not save the experience to '
                              f'{self.choice.experience_file}: {exc}', DriverSimWarning,
                              stacklevel=2)


@dataclass(frozen=True, slots=True)
class WeightFit:
    """The cost weights that best explain a driver's curve speeds (issue 14, item 4).

    J's scale is not identifiable (any multiple of W1, W2, W3 chooses alike), so W1 is held
    at `w_path_error` and W2, W3 are estimated relative to it.

    Attributes
    ----------
    w_path_error : float
        W1, held.
    w_lateral_accel, w_time : float
        W2 [s^2/m] and W3 [m/s].
    std_errors : dict
        ``{'w_lateral_accel': ..., 'w_time': ...}``, from the Gauss-Newton covariance.
    predicted_speeds_mps : (n,) ndarray
        The speeds the fitted weights choose, curve by curve.
    rms_speed_error_mps : float
        RMS of chosen minus observed speed.
    start : tuple of float
        (W2, W3) of the first-order-condition regression the fit started from.
    """

    w_path_error: float
    w_lateral_accel: float
    w_time: float
    std_errors: dict[str, float]
    predicted_speeds_mps: FloatArray
    rms_speed_error_mps: float
    start: tuple[float, float]


def fit_choice_weights(radius_m: npt.ArrayLike, width_m: npt.ArrayLike,
                       speed_mps: npt.ArrayLike,
                       predicted_error: Callable[[FloatArray, float, float], FloatArray],
                       speeds_mps: npt.ArrayLike, *, w_path_error: float = 1.0,
                       fit_lateral_accel: bool = True,
                       vehicle_width_m: float = VEHICLE_WIDTH_M) -> WeightFit:
    """Fit W2 and W3 of the 'cost' strategy to observed curve speeds.

    1. A start from the first-order condition at each observed speed, linear in the
       weights: ``W1 rho'(U) / tol + 2 W2 U |kappa| - W3 / U^2 = 0`` (least squares).
    2. Nonlinear least squares of the speeds `choose_speed` picks against the observed
       ones (``scipy.optimize.least_squares``, weights >= 0); standard errors from
       ``s^2 (J' J)^-1``.

    Parameters
    ----------
    radius_m, width_m, speed_mps : (n,) array_like
        Each curve's R, W and the mean speed driven there (e.g. `CurveObservation`).
    predicted_error : callable
        ``(speeds, curvature, width) -> rho_lambda`` the driver is taken to expect (e.g.
        `PathErrorSpeedChooser.prior_error_m`: its steering model's analytic prediction).
    speeds_mps : (m,) array_like
        Candidate speeds (the stable design bands), increasing, uniformly spaced.
    w_path_error : float, optional
        W1, held.
    fit_lateral_accel : bool, optional
        False holds W2 at 0 and fits W3 alone.
    vehicle_width_m : float, optional
        W_v.

    Returns
    -------
    WeightFit
        Weights, standard errors and the fitted speeds.

    Raises
    ------
    ConfigError
        With fewer curves than weights plus one, or observed speeds outside the
        candidate range.
    """
    from scipy.optimize import least_squares

    R = np.asarray(radius_m, dtype=float)
    W = np.asarray(width_m, dtype=float)
    U = np.asarray(speed_mps, dtype=float)
    grid = np.asarray(speeds_mps, dtype=float)
    n_w = 2 if fit_lateral_accel else 1
    if not (R.shape == W.shape == U.shape and R.size > n_w):
        raise ConfigError(f'fit_choice_weights needs radius, width and speed of more than '
                          f'{n_w} curves, of one length; got {R.size}, {W.size}, {U.size}')
    if np.any(grid[0] > U) or np.any(grid[-1] < U):
        raise ConfigError(f'observed speeds {U.min():.1f}-{U.max():.1f} m/s lie outside the '
                          f'candidate speeds {grid[0]:g}-{grid[-1]:g} m/s (where the steering '
                          'loop is stable); give the weight schedule the driver steers with, '
                          'which keeps it stable at the speeds driven')
    k = 1.0 / R
    tol = 0.5 * (W - vehicle_width_m)
    rho = [np.asarray(predicted_error(grid, float(kj), float(wj)), dtype=float)
           for kj, wj in zip(k, W)]
    slope = np.array([np.interp(u, grid, np.gradient(r, grid)) for u, r in zip(U, rho)])
    # 1. first-order condition: [2 U k, -1/U^2] . (W2, W3) = -W1 rho' / tol
    A = np.column_stack([2.0 * U * k, -1.0 / U ** 2])[:, 2 - n_w:]
    b = -w_path_error * slope / tol
    x0 = np.linalg.lstsq(A, b, rcond=None)[0]
    if np.any(x0 <= 0.0):   # not a minimum of J everywhere: W3 alone, W2 from small
        w3 = float(np.linalg.lstsq(A[:, -1:], b, rcond=None)[0][0])
        x0 = np.array([1e-4, w3])[2 - n_w:] if w3 > 0.0 else np.full(n_w, 1.0)

    def chosen(x: FloatArray) -> FloatArray:
        w2, w3 = (x[0], x[1]) if fit_lateral_accel else (0.0, x[0])
        c = PathErrorChoiceParams(w_path_error=w_path_error, w_lateral_accel=float(w2),
                                  w_time=max(float(w3), 1e-9))
        return np.array([choose_speed(grid, r, kj, wj, c,
                                      vehicle_width_m=vehicle_width_m).speed_mps
                         for r, kj, wj in zip(rho, k, W)])

    sol = least_squares(lambda x: chosen(x) - U, x0, bounds=(0.0, np.inf),
                        x_scale=np.maximum(np.abs(x0), 1e-3), diff_step=1e-2)
    resid = sol.fun
    dof = max(R.size - n_w, 1)
    s2 = float(resid @ resid) / dof
    try:
        cov = s2 * np.linalg.inv(sol.jac.T @ sol.jac)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(n_w, math.inf)
    names = ('w_lateral_accel', 'w_time')[2 - n_w:]
    est = dict(zip(names, (float(v) for v in sol.x)))
    return WeightFit(w_path_error=float(w_path_error),
                     w_lateral_accel=est.get('w_lateral_accel', 0.0), w_time=est['w_time'],
                     std_errors=dict(zip(names, (float(v) for v in se))),
                     predicted_speeds_mps=chosen(sol.x),
                     rms_speed_error_mps=float(np.sqrt(np.mean(resid ** 2))),
                     start=(float(x0[0]) if fit_lateral_accel else 0.0, float(x0[-1])))
