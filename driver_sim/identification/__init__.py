# SPDX-License-Identifier: Apache-2.0
"""Offline identification of driver steering models, Odhams (2006) chapter 4 and 5.1.3.

Pure numerics (numpy, scipy, statsmodels): arrays and frozen dataclasses in, frozen
results out; no files, no ROS, no printing. Modules, one noun each:

``data``         `IdentificationData`, `from_simulation`
``prediction``   the model prediction delta' (eq. 4.10) per model, `predict_steer`
``noise_model``  the ARMA noise model H' = C/A (eqs. 4.18, 4.19)
``results``      `FitOptions`, `FitResult`
``fit``          the iterative direct method (Figure 4.4), `fit_driver_model`,
                 `fit_delay_sweep`
``validation``   simulate-and-identify against Table 4.2, `validate`
"""

from __future__ import annotations

from driver_sim.identification.data import IdentificationData, from_simulation
from driver_sim.identification.fit import fit_delay_sweep, fit_driver_model
from driver_sim.identification.noise_model import (
    WHITE_NOISE_MODEL,
    NoiseModel,
    fit_noise_model,
    select_noise_model,
)
from driver_sim.identification.prediction import SteerPrediction, predict_steer
from driver_sim.identification.results import (
    FIT_FLAGS,
    PARAMETER_BOUNDS,
    FitOptions,
    FitResult,
)
from driver_sim.identification.validation import (
    TABLE_4_2,
    ValidationResult,
    ValidationSetup,
    validate,
)

__all__ = [
    'FIT_FLAGS',
    'PARAMETER_BOUNDS',
    'TABLE_4_2',
    'WHITE_NOISE_MODEL',
    'FitOptions',
    'FitResult',
    'IdentificationData',
    'NoiseModel',
    'SteerPrediction',
    'ValidationResult',
    'ValidationSetup',
    'fit_delay_sweep',
    'fit_driver_model',
    'fit_noise_model',
    'from_simulation',
    'predict_steer',
    'select_noise_model',
    'validate',
]
