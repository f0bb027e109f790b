# SPDX-License-Identifier: Apache-2.0
"""A recorded trial's summary figures (section 5.4.1) by the one rule of core.trial_summary."""

from __future__ import annotations

import numpy as np

from driver_sim.core.lateral_error import lane_departure
from driver_sim.core.trial_summary import (
    counted_samples,
    covered_duration_s,
    path_error_figures,
    steer_figures,
)
from driver_sim.io.trial_data import TrialData

__all__ = ['trial_summary']


def trial_summary(data: TrialData, *, vehicle_width_m: float = 2.0) -> dict[str, float]:
    """RMS steer, 95th percentiles and time out of lane after the warm-up (section 5.4.1).

    The rule of ``core.trial_summary``: the samples at least the trial's ``warmup_s`` after
    its first vehicle state count; each holds until the next (the last for no time). The
    steer figures and the duration are of the vehicle states (the angle the vehicle was
    steered with), the path-error figures and the buzzer time of the lateral errors.

    Parameters
    ----------
    data : TrialData
        A loaded trial.
    vehicle_width_m : float, optional
        W_v.

    Returns
    -------
    dict
        ``rms_steer_deg``, ``p95_steer_deg``, ``p95_lateral_error_m``,
        ``p95_heading_error_deg``, ``buzzer_time_s``, ``duration_s`` (after the warm-up),
        ``states`` (all, warm-up included), ``mean_speed_mps`` (the trial's speed, or the
        mean one of a free-speed trial).

    Raises
    ------
    BagFormatError
        If the bag lacks vehicle states or lateral errors.
    ConfigError
        If no sample is after the warm-up.
    """
    vs = data.stream('vehicle_state')
    le = data.stream('lateral_error')
    t0 = vs['time_s'][0]
    warm = data.metadata.warmup_s
    keep_v = counted_samples(vs['time_s'], t0, warm)
    keep_e = counted_samples(le['time_s'], t0, warm)
    e = le['lateral_error_m'][keep_e]
    out = lane_departure(e, le['lane_width_m'][keep_e], vehicle_width_m)
    return {
        **steer_figures(vs['steer_wheel_angle_rad'][keep_v]),
        **path_error_figures(le['time_s'][keep_e], e, le['heading_error_rad'][keep_e], out),
        'duration_s': covered_duration_s(vs['time_s'][keep_v]),
        'states': int(vs['time_s'].size),
        'mean_speed_mps': float(np.mean(vs['speed_mps'][keep_v])),
    }
