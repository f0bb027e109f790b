# SPDX-License-Identifier: Apache-2.0
"""A fit as the results store keeps it, made into its model again: the driver parameters
and the noise model of a row (`io.results_store`)."""

from __future__ import annotations

import json
import math
from typing import Any

from driver_sim.core.driver_model import DriverParams
from driver_sim.identification.noise_model import NoiseModel

__all__ = ['driver_params_of', 'noise_model_of']


def driver_params_of(row: dict[str, Any]) -> DriverParams:
    """The fitted driver of a row: its model, identified weights and NMS values, and the
    values its model held fixed (``fixed_json``: NMS, N_d)."""
    fixed = json.loads(row.get('fixed_json') or '{}')
    kw: dict[str, Any] = {'q_y': row['q_y'], 'q_theta': row['q_theta']}
    for name in ('nms_freq_hz', 'nms_damping'):
        value = row.get(name) if row.get(name) is not None else fixed.get(name)
        if value is not None:
            kw[name] = float(value)
    if 'delay_states' in fixed:
        kw['delay_states'] = int(fixed['delay_states'])
    return DriverParams(row['model'], **kw)


def noise_model_of(row: dict[str, Any]) -> NoiseModel:
    """The fitted noise model H' = C(q)/A(q) of a row."""
    ar = tuple(float(v) for v in json.loads(row.get('noise_ar_json') or '[1.0]'))
    ma = tuple(float(v) for v in json.loads(row.get('noise_ma_json') or '[1.0]'))
    return NoiseModel(ar or (1.0,), ma or (1.0,), math.nan, 'stored')
