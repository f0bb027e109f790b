# SPDX-License-Identifier: Apache-2.0
"""A free-speed trial's bag reduced to one observation per curve (Odhams 2006, section 2.2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from driver_sim.core.speed_curves import CurveObservation, curve_observations
from driver_sim.errors import BagFormatError
from driver_sim.io.trial_data import TrialData, load_trial

__all__ = ['trial_curves']

_TOPICS = ('vehicle_state', 'lateral_error')


def trial_curves(bag: str | Path | TrialData) -> list[CurveObservation]:
    """The constant-radius curve observations of a recorded trial.

    Speed and yaw rate (``vehicle_state``) are interpolated to the ``lateral_error`` stamps,
    whose distance along the road and lateral error are the online monitor's (Appendix D),
    so bags of a human on the rig and of a virtual driver are reduced alike.

    Parameters
    ----------
    bag : str, Path or TrialData
        A trial bag (recorder or ``driver-sim simulate --out``), or one already loaded.

    Returns
    -------
    list of CurveObservation
        In road order; empty if the road has no constant-radius curves.

    Raises
    ------
    BagFormatError
        If the bag is unreadable, lacks the road or one of the topics (named).
    """
    data = bag if isinstance(bag, TrialData) else load_trial(bag, topics=_TOPICS)
    if data.road is None:
        raise BagFormatError(f'{data.path} has no road message; record the road topic')
    vs, le = data.stream('vehicle_state'), data.stream('lateral_error')
    t = le['time_s']
    speed = np.interp(t, vs['time_s'], vs['speed_mps'])
    yaw_rate = np.interp(t, vs['time_s'], vs['yaw_rate_radps'])
    return curve_observations(data.road, le['s_m'], speed, le['lateral_error_m'],
                              yaw_rate_radps=yaw_rate)
