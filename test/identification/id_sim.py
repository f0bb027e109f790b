# SPDX-License-Identifier: Apache-2.0
"""Shared simulated trials for the identification tests (cached per session)."""

from __future__ import annotations

import warnings
from functools import lru_cache

import numpy as np

from driver_sim.core.closed_loop import SimulationResult, simulate_closed_loop
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.errors import DriverSimWarning

ROAD = RandomRoadParams(cutoff_cycles_per_m=0.05)


@lru_cache(maxsize=64)
def simulate(model: str, *, speed_mps: float = 20.0, duration_s: float = 40.0,
             delay_s: float = 0.2, noise_deg: float = 0.0, colour: str = 'M',
             coupling: str = 'held', seed: int = 0) -> SimulationResult:
    """A closed-loop run of the thesis's validation driver {0.05, 5}, omega_n = 1 Hz."""
    rng = np.random.default_rng(seed)
    road = random_road(speed_mps * (duration_s + 5.0), ROAD, rng=rng)
    params = VirtualDriverParams(driver=DriverParams(model), loop_delay_s=delay_s,
                                 noise=NoiseParams(rms_rad=float(np.deg2rad(noise_deg)),
                                                   colour=colour))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', DriverSimWarning)   # the 4 s preview residual
        return simulate_closed_loop(road, params, speed_mps=speed_mps, duration_s=duration_s,
                                    rng=rng, nms_coupling=coupling)
