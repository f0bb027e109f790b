# SPDX-License-Identifier: Apache-2.0
"""Predict a stored fit on another trial (``driver-sim compare``, MATLAB's ``compare``).

The fitted driver (weights, NMS, N_d), its delay and its noise model are taken from the
results store; the trial's measured steer is predicted with them (`predict_steer`) over the
same window a fit of that trial would score (the delay, then ``FitOptions.warmup_s`` and
``noise_warmup_s``), and scored as a fit is: Xi(upsilon), Xi(eps) and VAF
(`prediction_scores`), with the residual tests of `identification.diagnostics`. A model
that generalises predicts a new trial of the same subject and speed about as well as it
fitted its own.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.analysis.trial_identification import identification_data_from_trial
from driver_sim.identification import FitOptions, IdentificationData, predict_steer
from driver_sim.identification.diagnostics import (
    ResidualDiagnostics,
    prediction_scores,
    residual_diagnostics,
    window_inputs,
)
from driver_sim.io.trial_data import load_trial
from driver_sim.offline.stored_fit import driver_params_of, noise_model_of

__all__ = ['Comparison', 'compare_fit']

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Comparison:
    """A stored fit predicted on one trial.

    Attributes
    ----------
    fit : dict
        The store row of the fit.
    bag : Path
        The trial predicted.
    distance_m : (m,) ndarray
        S along the road of the scored samples (S_p0, from the road's start) [m].
    sample_period_s : float
        T [s].
    measured_rad, predicted_rad : (m,) ndarray
        delta and delta' over the scored window [rad].
    xi_upsilon_deg, xi_eps_deg, vaf_percent : float
        As a fit's, on this trial.
    diagnostics : ResidualDiagnostics
        Residual tests of eps on this trial.
    """

    fit: dict[str, Any]
    bag: Path
    distance_m: FloatArray
    sample_period_s: float
    measured_rad: FloatArray
    predicted_rad: FloatArray
    xi_upsilon_deg: float
    xi_eps_deg: float
    vaf_percent: float
    diagnostics: ResidualDiagnostics

    def summary(self) -> dict[str, Any]:
        """Plain figures of the comparison, beside the fit's own."""
        return {'fit_id': self.fit.get('id'), 'model': self.fit.get('model'),
                'delay_s': self.fit.get('delay_s'), 'bag': str(self.bag),
                'fitted_on': self.fit.get('bag_path'), 'n_samples': int(self.measured_rad.size),
                'xi_upsilon_deg': self.xi_upsilon_deg, 'xi_eps_deg': self.xi_eps_deg,
                'vaf_percent': self.vaf_percent,
                'fit_xi_upsilon_deg': self.fit.get('xi_upsilon_deg'),
                'fit_vaf_percent': self.fit.get('vaf_percent'),
                'acf_outside_99': self.diagnostics.acf_outside,
                'xcorr_outside_99': {k: self.diagnostics.xcorr_outside(k)
                                     for k in self.diagnostics.xcorr}}


def _window_delay_s(row: dict[str, Any]) -> float:
    """The delay the fit's cost window started after: the longest of a sweep or search,
    else its own."""
    stored = json.loads(row.get('options_json') or '{}')
    return max(float(stored.get('window_delay_s') or 0.0), float(row['delay_s']))


def _options(row: dict[str, Any]) -> FitOptions:
    """The warm-up and NMS-state settings the fit used (defaults for older rows)."""
    stored = json.loads(row.get('options_json') or '{}')
    defaults = FitOptions()
    return FitOptions(warmup_s=float(stored.get('warmup_s', defaults.warmup_s)),
                      noise_warmup_s=float(stored.get('noise_warmup_s',
                                                      defaults.noise_warmup_s)),
                      nms_states=str(stored.get('nms_states', defaults.nms_states)))


def compare_fit(row: dict[str, Any], bag: str | Path, *,
                data: IdentificationData | None = None) -> Comparison:
    """Predict the fit `row` (a results-store row) on the trial `bag`.

    Raises
    ------
    DriverSimError
        A bag that cannot be read or identified from (BagFormatError, ConfigError), or a
        model with no LQR solution at the trial's speed (ModelError).
    """
    if data is None:
        data = identification_data_from_trial(
            load_trial(bag), allow_applied_steer='applied_steer' in (row.get('flags') or ''))
    opts = _options(row)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        pred = predict_steer(data, driver_params_of(row), delay_s=float(row['delay_s']),
                             nms_states=opts.nms_states)
    period = data.sample_period_s
    # the fit's window: after the longest delay of its sweep or search (fit_driver_model)
    extra = int(round((_window_delay_s(row) - float(row['delay_s'])) / period))
    start = pred.start_index + extra + int(round(opts.warmup_s / period))
    skip = int(round(opts.noise_warmup_s / period))
    measured = data.steer_wheel_angle_rad[start:]
    predicted = pred.steer_wheel_angle_rad[start:]
    ups = measured - predicted
    eps = noise_model_of(row).whiten(ups)[skip:]
    xi_u, xi_e, vaf = prediction_scores(measured[skip:], ups[skip:], eps)
    k0 = start + skip
    diag = residual_diagnostics(eps, window_inputs(
        data.preview_offsets_m[k0:], data.lateral_velocity_mps[k0:], data.yaw_rate_radps[k0:]))
    distance = (data.s_m[k0:] if data.s_m is not None     # S along the road, from its start
                else data.speed_mps * period * np.arange(k0, data.n_samples))
    return Comparison(row, Path(bag), distance, period, measured[skip:], predicted[skip:], xi_u,
                      xi_e, vaf, diag)
