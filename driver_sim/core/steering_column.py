# SPDX-License-Identifier: Apache-2.0
"""Steering-column feel: spring and damper of the simulator wheel, Odhams (2006) Table A.6.2.

The thesis's wheel motor returns the column with a torque proportional to the wheel angle
with light damping (sections 2.1.4, 5.1.1)::

    T_demand = -(K_col delta + lambda_col d delta / dt)

with K_col = 0.08 N m/deg and lambda_col = 0.004 N m s/deg. With the column inertia J and
a hand torque T_hand the wheel then obeys ``J delta'' = T_demand + T_hand``: a second-order
system with natural frequency ``sqrt(K_col / J)`` and damping ratio
``lambda_col / (2 sqrt(K_col J))``.
"""

from __future__ import annotations

import numpy as np

from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams

__all__ = ['column_natural_frequency_hz', 'column_torque_nm']


def column_torque_nm(steer_wheel_angle_rad: float, steer_wheel_rate_radps: float,
                     params: VehicleParams = DEFAULT_VEHICLE) -> float:
    """Torque the wheel motor should apply [N m], positive turning the wheel left.

    Parameters
    ----------
    steer_wheel_angle_rad : float
        delta [rad].
    steer_wheel_rate_radps : float
        d delta / dt [rad/s].
    params : VehicleParams, optional
        K_col and lambda_col.

    Returns
    -------
    float
        ``-(K_col delta + lambda_col delta_dot)``.
    """
    return -(params.column_stiffness_nm_per_rad * float(steer_wheel_angle_rad)
             + params.column_damping_nms_per_rad * float(steer_wheel_rate_radps))


def column_natural_frequency_hz(params: VehicleParams = DEFAULT_VEHICLE) -> float:
    """``sqrt(K_col / J) / (2 pi)`` [Hz] of the wheel under its own spring.

    Parameters
    ----------
    params : VehicleParams, optional
        K_col and the column inertia J.

    Returns
    -------
    float
        The undamped natural frequency of the column [Hz].
    """
    return float(np.sqrt(params.column_stiffness_nm_per_rad / params.column_inertia_kgm2)
                 / (2.0 * np.pi))
