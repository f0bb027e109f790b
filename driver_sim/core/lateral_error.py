# SPDX-License-Identifier: Apache-2.0
"""Lateral and heading error: exact (App. C, any road) and online intrinsic (App. D).

The online integrator advances the vehicle's position in road coordinates (S_t, e_y)
from its lateral velocity, yaw and speed alone (eqs. D.5-D.11)::

    d S_t / dt = V cos(psi - psi_t(S_t)) / (1 - kappa(S_t) e_y)        (D.9)
    d e_y / dt = V sin(psi - psi_t(S_t))                                (D.11)

with ``V = sqrt(U^2 + v^2)`` (D.6) and the velocity direction ``psi = theta +
atan(v / U)`` (D.8, Figure D.2). Here e_y and the curvature kappa are both positive to
the left (``conventions``); the thesis's D.2 measures e_y from the centre of curvature, so
its denominator ``1 + Y_err d psi_t / d S_t`` is the same expression with e_y = -Y_err.
Each step is integrated with Heun's method using the inputs at both ends of the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from driver_sim.core.conventions import wrap_angle_rad
from driver_sim.core.road import Road, project_point, project_trajectory
from driver_sim.errors import ConfigError

__all__ = [
    'IntrinsicLateralError',
    'LateralErrorSample',
    'TrajectoryErrors',
    'exact_lateral_error',
    'exact_trajectory_errors',
    'lane_departure',
    'lane_margin_m',
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class LateralErrorSample:
    """Where the vehicle is relative to the road.

    Attributes
    ----------
    s_m : float
        Distance along the spine of the perpendicular foot [m].
    lateral_error_m : float
        e_y [m], positive when the vehicle is left of the spine.
    heading_error_rad : float
        Vehicle yaw minus spine heading at the foot, wrapped to [-pi, pi) [rad].
    """

    s_m: float
    lateral_error_m: float
    heading_error_rad: float


def exact_lateral_error(road: Road, x_m: float, y_m: float, yaw_rad: float, *,
                        s_hint_m: float | None = None) -> LateralErrorSample:
    """Lateral error by the exact perpendicular foot (Appendix C, generalised).

    Parameters
    ----------
    road : Road
        The road.
    x_m, y_m, yaw_rad : float
        Vehicle position [m] and yaw [rad].
    s_hint_m : float, optional
        Previous foot, to follow the vehicle along a road that passes near itself.

    Returns
    -------
    LateralErrorSample
        Foot, signed distance and heading error.
    """
    p = project_point(road, x_m, y_m, s_hint_m=s_hint_m)
    return LateralErrorSample(float(p.s_m), float(p.lateral_error_m),
                              float(wrap_angle_rad(yaw_rad - float(p.road_heading_rad))))


@dataclass(frozen=True, slots=True)
class TrajectoryErrors:
    """`exact_lateral_error` along a whole run, with the lane width there.

    Attributes
    ----------
    s_m, lateral_error_m, heading_error_rad, lane_width_m : (n,) ndarray
        Perpendicular foot [m], e_y [m], heading error wrapped to (-pi, pi] [rad], W [m].
    """

    s_m: FloatArray
    lateral_error_m: FloatArray
    heading_error_rad: FloatArray
    lane_width_m: FloatArray


def exact_trajectory_errors(road: Road, x_m: npt.ArrayLike, y_m: npt.ArrayLike,
                            yaw_rad: npt.ArrayLike, *, s_start_m: float | None
                            ) -> TrajectoryErrors:
    """Exact lateral and heading errors of successive vehicle poses (Appendix C, any road).

    Parameters
    ----------
    road : Road
        The road.
    x_m, y_m, yaw_rad : (n,) array_like
        The run's poses [m, m, rad], in order (each foot is searched near the last).
    s_start_m : float or None
        Where to look for the first foot; a global search when None.

    Returns
    -------
    TrajectoryErrors
        Arrays of shape (n,).
    """
    proj = project_trajectory(road, x_m, y_m, s_start_m=s_start_m)
    # atan2 form: exact for small errors (wrap_angle_rad's modulo rounds at ~4e-16 rad)
    heading = np.angle(np.exp(1j * (np.asarray(yaw_rad, dtype=float) - proj.road_heading_rad)))
    return TrajectoryErrors(proj.s_m, proj.lateral_error_m, np.asarray(heading),
                            road.width_at(proj.s_m))


def lane_margin_m(width_m: npt.ArrayLike, vehicle_width_m: float) -> FloatArray:
    """Largest |e_y| that keeps the vehicle in its lane, ``(W - W_v) / 2`` [m] (2.1.6).

    Parameters
    ----------
    width_m : array_like
        Lane width W [m].
    vehicle_width_m : float
        W_v [m] (2.0, Table A.6.2).

    Returns
    -------
    ndarray
        The margin [m], same shape as `width_m`.
    """
    return np.asarray((np.asarray(width_m, dtype=float) - vehicle_width_m) / 2.0)


def lane_departure(lateral_error_m: npt.ArrayLike, width_m: npt.ArrayLike,
                   vehicle_width_m: float) -> npt.NDArray[np.bool_]:
    """True where the vehicle has left its lane: ``|e_y| > (W - W_v) / 2`` (section 2.1.6).

    Parameters
    ----------
    lateral_error_m : array_like
        e_y [m].
    width_m : array_like
        Lane width W at the same points [m].
    vehicle_width_m : float
        W_v [m] (2.0, Table A.6.2).

    Returns
    -------
    ndarray of bool
        The buzzer state.
    """
    e = np.abs(np.asarray(lateral_error_m, dtype=float))
    return np.asarray(e > lane_margin_m(width_m, vehicle_width_m))


class IntrinsicLateralError:
    """Online lateral error in intrinsic coordinates (Appendix D), cheap enough for 500 Hz.

    Parameters
    ----------
    road : Road
        The road.
    s_m, lateral_error_m : float
        Initial position in road coordinates; use `from_pose` to start from an exact
        projection.
    """

    def __init__(self, road: Road, s_m: float, lateral_error_m: float) -> None:
        if not (np.isfinite(s_m) and np.isfinite(lateral_error_m)):
            raise ConfigError(f'initial (s_m, lateral_error_m) must be finite, got '
                              f'({s_m!r}, {lateral_error_m!r})')
        self.road = road
        self.s_m = float(s_m)
        self.lateral_error_m = float(lateral_error_m)
        self._last: tuple[float, float] | None = None   # (velocity direction, speed)

    @classmethod
    def from_pose(cls, road: Road, x_m: float, y_m: float) -> IntrinsicLateralError:
        """Start at the exact perpendicular foot of the vehicle's position."""
        p = project_point(road, x_m, y_m)
        return cls(road, float(p.s_m), float(p.lateral_error_m))

    def _rates(self, s: float, e: float, psi: float, speed: float) -> tuple[float, float]:
        heading, kappa, _ = self.road.local(s)
        rel = psi - heading
        return speed * math.cos(rel) / (1.0 - kappa * e), speed * math.sin(rel)

    def update(self, lateral_velocity_mps: float, yaw_rad: float, speed_mps: float,
               dt_s: float) -> LateralErrorSample:
        """Advance by `dt_s` to a new vehicle sample and return the error there.

        Parameters
        ----------
        lateral_velocity_mps : float
            v at the end of the step [m/s].
        yaw_rad : float
            theta at the end of the step [rad].
        speed_mps : float
            U at the end of the step [m/s].
        dt_s : float
            Time since the previous sample [s]; 0 only re-evaluates the heading error.

        Returns
        -------
        LateralErrorSample
            The error at the end of the step.
        """
        psi_new = yaw_rad + math.atan2(lateral_velocity_mps, speed_mps)
        v_new = math.hypot(speed_mps, lateral_velocity_mps)
        psi_old, v_old = self._last if self._last is not None else (psi_new, v_new)
        if dt_s > 0.0:
            s0, e0 = self.s_m, self.lateral_error_m
            ds0, de0 = self._rates(s0, e0, psi_old, v_old)
            s1, e1 = s0 + dt_s * ds0, e0 + dt_s * de0
            ds1, de1 = self._rates(s1, e1, psi_new, v_new)
            self.s_m = s0 + 0.5 * dt_s * (ds0 + ds1)
            self.lateral_error_m = e0 + 0.5 * dt_s * (de0 + de1)
        self._last = (float(psi_new), v_new)
        d = yaw_rad - self.road.local(self.s_m)[0]
        heading_error = (d + math.pi) % (2.0 * math.pi) - math.pi   # wrap to [-pi, pi)
        return LateralErrorSample(self.s_m, self.lateral_error_m, heading_error)
