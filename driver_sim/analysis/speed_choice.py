# SPDX-License-Identifier: Apache-2.0
"""The chapter-2 speed-choice analysis of free-speed trials (Odhams 2006, sections 2.2-2.4).

Each bag's constant-radius curves become one observation each (mean speed, lateral
acceleration, lateral errors: section 2.2, `analysis.trial_curves`); the curves of all bags
given are pooled and every model of ``core.speed_models`` is fitted, per width or radius
where the thesis does; with enough curves the path-error hypothesis (``core.path_error``:
eq. 2.7 percentiles and the Table 2.10 prediction errors) is evaluated too.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from driver_sim.analysis.trial_curves import trial_curves
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.path_error import prediction_errors, risk_percentiles
from driver_sim.core.path_error_speed import WeightFit, fit_choice_weights
from driver_sim.core.road import Road
from driver_sim.core.speed_control import FreeSpeedDriver, SpeedChoiceParams
from driver_sim.core.speed_curves import CurveObservation
from driver_sim.core.speed_models import SPEED_MODELS, SpeedModelFit, fit_speed_model
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError, DriverSimWarning
from driver_sim.io.bag_paths import expand_bags

__all__ = ['MIN_CURVES_PATH_ERROR', 'SpeedChoiceAnalysis', 'analyse_speed_choice',
           'path_error_weights']

#: Curves needed (each with lateral-error samples) before the path-error hypothesis is
#: evaluated: the eq.-2.3 surface of Table 2.10 has 4 coefficients.
MIN_CURVES_PATH_ERROR = 5


@dataclass(frozen=True, slots=True)
class SpeedChoiceAnalysis:
    """The curves of a set of free-speed trials and every model fitted to them.

    Attributes
    ----------
    curves : tuple of CurveObservation
        Every curve of every bag, bag by bag in the order given, in road order within one.
    curve_bags : tuple of Path
        The bag each curve of `curves` came from (same order).
    fits : dict
        Model name -> list of SpeedModelFit (one per group; empty when no group has enough
        curves for the model).
    risk_percentiles : dict or None
        Width [m] -> lambda_W in [0, 100] (eq. 2.7); None with fewer than
        `MIN_CURVES_PATH_ERROR` curves or a curve without lateral-error samples.
    prediction_errors : dict or None
        Table 2.10: ``{'surface': {...}, 'path_error': {...}}`` with ``mean_mps``,
        ``std_mps``, ``n_curves``; None when `risk_percentiles` is.
    """

    curves: tuple[CurveObservation, ...]
    curve_bags: tuple[Path, ...]
    fits: dict[str, list[SpeedModelFit]]
    risk_percentiles: dict[float, float] | None
    prediction_errors: dict[str, dict[str, float]] | None


def analyse_speed_choice(bags: Iterable[str | Path], *,
                         models: Sequence[str] | None = None) -> SpeedChoiceAnalysis:
    """Reduce free-speed trial bags to curves and fit the speed-choice models to them.

    Parameters
    ----------
    bags : iterable of str or Path
        Trial bags, or directories holding bags (searched recursively).
    models : sequence of str, optional
        Keys of ``core.speed_models.SPEED_MODELS`` to fit (default: every model).

    Returns
    -------
    SpeedChoiceAnalysis
        The pooled curves and the fits.

    Raises
    ------
    ConfigError
        If a model is unknown, a path does not exist or holds no bag, or the bags hold no
        constant-radius curve.
    BagFormatError
        If a bag is unreadable or lacks the road, ``vehicle_state`` or ``lateral_error``.

    Warns
    -----
    DriverSimWarning
        If every curve was driven at one speed (fixed-speed trials: there is no chosen
        speed to model).
    """
    names = list(SPEED_MODELS) if models is None else list(models)
    bad = [m for m in names if m not in SPEED_MODELS]
    if bad:
        raise ConfigError(f'unknown speed-choice model(s) {", ".join(bad)}; valid: '
                          f'{", ".join(SPEED_MODELS)}')
    curves: list[CurveObservation] = []
    curve_bags: list[Path] = []
    for bag in expand_bags(bags):
        for c in trial_curves(bag):
            curves.append(c)
            curve_bags.append(bag)
    if not curves:
        raise ConfigError('no constant-radius curves in the bags given; speed choice is '
                          'analysed on curve roads (kind: chapter2 or curve_180)')
    speeds = [c.mean_speed_mps for c in curves]
    if len(curves) > 1 and max(speeds) - min(speeds) < 0.1:
        warnings.warn(f'every curve was driven at {speeds[0]:.1f} m/s: these look like '
                      'fixed-speed trials, and speed-choice models need the speed the driver '
                      'chose (speed_mps: 0)', DriverSimWarning, stacklevel=2)
    fits = {m: fit_speed_model(curves, m, allow_empty=True) for m in names}
    risk = errors = None
    if len(curves) >= MIN_CURVES_PATH_ERROR and all(c.lateral_error_m.size for c in curves):
        risk = risk_percentiles(curves)
        errors = prediction_errors(curves)
    return SpeedChoiceAnalysis(curves=tuple(curves), curve_bags=tuple(curve_bags), fits=fits,
                               risk_percentiles=risk, prediction_errors=errors)


def path_error_weights(curves: Sequence[CurveObservation], driver: VirtualDriverParams,
                       speed_choice: SpeedChoiceParams | None = None, *,
                       vehicle: VehicleParams = DEFAULT_VEHICLE,
                       fit_lateral_accel: bool = True) -> WeightFit:
    """The path-error hypothesis fitted to recorded curve speeds (section 2.3; issue 14).

    The driver is taken to predict its path error as `driver` would, analytically
    (`core.predicted_path_error`; for a subject: its identified steering model), with the
    prior, percentile and steering schedules of `speed_choice`; W2 and W3 of
    ``J = W1 rho / tol + W2 Gamma + W3 / U`` are fitted to the curves' mean speeds with W1
    held (`core.path_error_speed.fit_choice_weights`). In the cost strategy W1 and the
    prior's scale enter only as their product, so the prior is not identified apart from
    W1.

    Parameters
    ----------
    curves : sequence of CurveObservation
        E.g. ``analyse_speed_choice(bags).curves``.
    driver : VirtualDriverParams
        The steering model (its noise sets the predicted error).
    speed_choice : SpeedChoiceParams, optional
        Schedules, prior and W1 (default: the path-error defaults).
    vehicle : VehicleParams, optional
        The vehicle driven.
    fit_lateral_accel : bool, optional
        False holds W2 at 0.

    Returns
    -------
    WeightFit
        Weights with standard errors, and the speeds they choose.
    """
    sc = replace(speed_choice or SpeedChoiceParams(), model='path_error')
    widths = sorted({c.width_m for c in curves})
    if not widths:
        raise ConfigError('no curves to fit the path-error weights to')
    # a stand-in road, straight, 100 m per lane width: the designs and the stability cap
    # need only the widths
    n = len(widths) + 1
    road = Road(100.0 * np.arange(n), np.zeros(n), np.array([*widths, widths[-1]]),
                name='lane widths of the curves')
    chooser = FreeSpeedDriver(driver, sc, road, vehicle).chooser
    assert chooser is not None
    return fit_choice_weights([c.radius_m for c in curves], [c.width_m for c in curves],
                              [c.mean_speed_mps for c in curves], chooser.prior_error_m,
                              chooser.speeds_mps, w_path_error=sc.path_error.w_path_error,
                              fit_lateral_accel=fit_lateral_accel,
                              vehicle_width_m=vehicle.vehicle_width_m)
