# SPDX-License-Identifier: Apache-2.0
"""Signs, frames, units and state orderings used everywhere in driver_sim (stated once, here).

Frames (ISO 8855): ground-fixed x forward along the initial road direction, y to the
**left**, yaw (heading) positive anticlockwise seen from above. The vehicle frame has x
along the vehicle's centre line and y to its left.

Signals and signs:

* ``delta`` is the **steering-wheel** angle [rad], positive to the left (anticlockwise
  wheel rotation turns the car left). The front-wheel angle is ``delta / K_sw``
  (Odhams 2006, eq. 2.1 / 3.1).
* ``v`` (nu in the thesis) is the lateral velocity of the centre of mass in the vehicle
  frame [m/s]; ``omega`` the yaw rate [rad/s]; ``theta`` the yaw angle [rad]; ``U`` the
  forward speed [m/s].
* The LQR control law follows MATLAB ``dlqr``: ``delta = -K z`` (Odhams eq. 3.15 read
  with the sign that reproduces Figures 3.15-3.20: k_omega, k_v > 0).
* Lateral error ``e_y`` is the signed perpendicular distance of the vehicle's centre of
  mass from the road spine, positive when the vehicle is to the **left** of the spine.
  Heading error is vehicle yaw minus road heading at the perpendicular point.
* A preview offset ``y_p`` is the lateral position of a road point in the vehicle frame,
  positive when the road is to the left of the vehicle (Odhams eqs. 3.28-3.33).
* Road curvature ``d psi_t / d S_t`` is positive for a left-hand bend.

Ground-frame LQR state of the 2DOF model (Odhams eq. 3.10)::

    z = [v, omega, y, theta, y_r0, y_r1, ..., y_rn]

Other models put their extra states in front of the vehicle states (delay states for
G_IV, NMS states ``[delta, delta_dot]`` for G_VI-G_VIII), see ``driver_model``.

Simulation state of the vehicle (``vehicle_model.SIM_STATE_FIELDS``)::

    [x_m, y_m, yaw_rad, lateral_velocity_mps, yaw_rate_radps, speed_mps]

Units are SI inside the core; degrees appear only at the command line and in plots.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    'DEG_PER_RAD',
    'GRAVITY_MPS2',
    'LATERAL_STATES',
    'SIM_STATE_FIELDS',
    'deg',
    'rad',
    'wrap_angle_rad',
]

DEG_PER_RAD = 180.0 / np.pi
GRAVITY_MPS2 = 9.81

#: Order of the ground-frame vehicle states of the 2DOF model, eq. 3.3.
LATERAL_STATES = ('v', 'omega', 'y', 'theta')

#: Order of the vehicle simulation state vector.
SIM_STATE_FIELDS = ('x_m', 'y_m', 'yaw_rad', 'lateral_velocity_mps', 'yaw_rate_radps',
                    'speed_mps')


def deg(value_rad: float) -> float:
    """Return `value_rad` in degrees (for reporting only).

    Parameters
    ----------
    value_rad : float
        Angle [rad].

    Returns
    -------
    float
        The same angle [deg].
    """
    return float(value_rad) * DEG_PER_RAD


def rad(value_deg: float) -> float:
    """Return `value_deg` in radians (for parsing user input only).

    Parameters
    ----------
    value_deg : float
        Angle [deg].

    Returns
    -------
    float
        The same angle [rad].
    """
    return float(value_deg) / DEG_PER_RAD


def wrap_angle_rad(angle_rad: np.ndarray | float) -> np.ndarray:
    """Wrap angles to ``[-pi, pi)``.

    Parameters
    ----------
    angle_rad : float or ndarray
        Angle(s) [rad].

    Returns
    -------
    ndarray
        The same angles wrapped to ``[-pi, pi)`` [rad].
    """
    a = np.asarray(angle_rad, dtype=float)
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi)
