# SPDX-License-Identifier: Apache-2.0
"""Longitudinal model of the simulator, Odhams (2006) Appendix B, eq. B.1.

``M dU/dt = sat(phi P_max / U) - (A C_d) U^2 - F_roll`` where the throttle/brake
``phi`` is in [-1, 1] (negative brakes) and ``sat`` limits the tyre force to what gives
1 g (the traction limit). The drag product A*C_d = 4 (no 1/2 rho) gives the stated top
speed of about 65 m/s at 1000 kW. The vehicle does not roll backwards: at standstill
only positive force moves it.
"""

from __future__ import annotations

import numpy as np

from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams

__all__ = ['STANDSTILL_SPEED_MPS', 'longitudinal_accel_mps2', 'top_speed_mps',
           'tyre_force_n']

#: Below this speed P/U is replaced by the traction limit and rolling resistance fades.
STANDSTILL_SPEED_MPS = 0.1


def tyre_force_n(speed_mps: float, throttle: float,
                 params: VehicleParams = DEFAULT_VEHICLE) -> float:
    """Engine or brake force at the tyres, saturated at the traction limit [N].

    Parameters
    ----------
    speed_mps : float
        U [m/s], >= 0.
    throttle : float
        phi in [-1, 1]; values outside are clipped (a pedal's calibration may overshoot).
    params : VehicleParams, optional
        Vehicle.

    Returns
    -------
    float
        ``clip(phi P_max / U, -M a_max, M a_max)`` [N].
    """
    phi = float(np.clip(throttle, -1.0, 1.0))
    limit = params.mass_kg * params.max_accel_mps2
    force = phi * params.max_power_w / max(float(speed_mps), STANDSTILL_SPEED_MPS)
    return float(np.clip(force, -limit, limit))


def longitudinal_accel_mps2(speed_mps: float, throttle: float,
                            params: VehicleParams = DEFAULT_VEHICLE) -> float:
    """dU/dt of eq. B.1 [m/s^2].

    Parameters
    ----------
    speed_mps : float
        U [m/s].
    throttle : float
        phi in [-1, 1] (clipped).
    params : VehicleParams, optional
        Vehicle.

    Returns
    -------
    float
        Acceleration; never negative at standstill.
    """
    u = max(float(speed_mps), 0.0)
    roll = params.rolling_resistance_n * min(u / STANDSTILL_SPEED_MPS, 1.0)
    force = tyre_force_n(u, throttle, params) - params.drag_coefficient_kgpm * u * u - roll
    accel = force / params.mass_kg
    if u <= 0.0 and accel < 0.0:
        return 0.0
    return float(accel)


def top_speed_mps(params: VehicleParams = DEFAULT_VEHICLE) -> float:
    """Speed at full throttle where drive force equals drag plus rolling resistance [m/s].

    Parameters
    ----------
    params : VehicleParams, optional
        Vehicle.

    Returns
    -------
    float
        About 62.7 m/s for the Appendix B values ("approximately 65 m/s", section 2.1.4).
    """
    def net(u: float) -> float:
        return longitudinal_accel_mps2(u, 1.0, params)

    from scipy.optimize import brentq  # on first use: scipy.optimize loads in ~0.4 s

    return float(brentq(net, 1.0, 1000.0))
