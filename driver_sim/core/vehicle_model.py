# SPDX-License-Identifier: Apache-2.0
"""Linear 2DOF bicycle model and its parameters, Odhams (2006) eqs. 2.1-2.2, 3.1-3.5, App. A."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = [
    'DEFAULT_VEHICLE',
    'TABLE_A61_VEHICLE',
    'TABLE_A62_VEHICLE',
    'VehicleParams',
    'bicycle_matrices',
    'discretize_zoh',
    'steady_yaw_rate_gain',
]

FloatArray = npt.NDArray[np.float64]

#: Positive-definite fields; everything else may be zero.
_MAY_BE_ZERO = frozenset({'rolling_resistance_n', 'column_damping_nms_per_rad',
                          'column_inertia_kgm2'})


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Single-track vehicle with its longitudinal model and steering column, SI units.

    Defaults are thesis Table A.6.2 (vehicle of chapters 3-5) and Appendix B.

    Attributes
    ----------
    cornering_stiffness_front_npr, cornering_stiffness_rear_npr : float
        Axle cornering stiffness C_f, C_r [N/rad] (Table A.6.2: 152386).
    cg_to_front_axle_m, cg_to_rear_axle_m : float
        a, b [m] (Table A.6.2: 1.2, 1.4).
    mass_kg : float
        M [kg] (1673).
    yaw_inertia_kgm2 : float
        I [kg m^2] (2811).
    steering_ratio : float
        K_sw, steering-wheel angle per front-wheel angle [-] (16, eq. 2.1).
    vehicle_width_m : float
        W_v [m] (2.0); the lane is left when ``|e_y| > (W - W_v) / 2`` (section 2.1.6).
    column_stiffness_nm_per_rad : float
        Spring return on the column, K_col = 0.08 N m/deg [N m/rad] (Table A.6.2).
    column_damping_nms_per_rad : float
        Column damping, lambda_col = 0.004 N m s/deg [N m s/rad] (Table A.6.2).
    column_inertia_kgm2 : float
        Inertia of wheel, column and motor [kg m^2]. Not in the thesis; 0.04 is a typical
        direct-drive simulator wheel. Used only by the wheel emulator.
    max_power_w : float
        P_max of engine and brakes [W] (Appendix B: 1000 kW).
    drag_coefficient_kgpm : float
        Product A*C_d multiplying U^2 in F_drag [N/(m/s)^2] (Appendix B: 4, no 1/2 rho,
        which gives the stated top speed of about 65 m/s).
    rolling_resistance_n : float
        F_roll [N]. Appendix B names but does not give it; 0.015 M g is used (a passenger
        car tyre on asphalt), which lowers the top speed by 0.33 m/s (63.0 to 62.7).
    max_accel_mps2 : float
        Traction saturation of the longitudinal tyre force [m/s^2] (Appendix B: 1 g).
    """

    cornering_stiffness_front_npr: float = param(152386.0, unit='N/rad', doc='C_f, Table '
                                                 'A.6.2', range=(1e3, 1e7))
    cornering_stiffness_rear_npr: float = param(152386.0, unit='N/rad', doc='C_r, Table '
                                                'A.6.2', range=(1e3, 1e7))
    cg_to_front_axle_m: float = param(1.2, unit='m', doc='a', range=(0.1, 10.0))
    cg_to_rear_axle_m: float = param(1.4, unit='m', doc='b', range=(0.1, 10.0))
    mass_kg: float = param(1673.0, unit='kg', doc='M', range=(10.0, 1e5))
    yaw_inertia_kgm2: float = param(2811.0, unit='kg m^2', doc='I', range=(1.0, 1e6))
    steering_ratio: float = param(16.0, unit='-', doc='K_sw, wheel angle per road-wheel '
                                  'angle (eq. 2.1)', range=(1.0, 100.0))
    vehicle_width_m: float = param(2.0, unit='m', doc='W_v (section 2.1.6)', range=(0.1, 5.0))
    column_stiffness_nm_per_rad: float = param(0.08 * 180.0 / np.pi, unit='N m/rad',
                                               doc='K_col (0.08 N m/deg)', range=(0.0, 100.0))
    column_damping_nms_per_rad: float = param(0.004 * 180.0 / np.pi, unit='N m s/rad',
                                              doc='lambda_col (0.004 N m s/deg)',
                                              range=(0.0, 100.0))
    column_inertia_kgm2: float = param(0.04, unit='kg m^2', doc='wheel + column + motor '
                                       'inertia (not in the thesis)', range=(0.0, 10.0))
    max_power_w: float = param(1.0e6, unit='W', doc='P_max, Appendix B', range=(1.0, 1e8))
    drag_coefficient_kgpm: float = param(4.0, unit='N/(m/s)^2', doc='A C_d, Appendix B',
                                         range=(0.0, 100.0))
    rolling_resistance_n: float = param(0.015 * 1673.0 * 9.81, unit='N', doc='F_roll '
                                        '(0.015 M g)', range=(0.0, 1e5))
    max_accel_mps2: float = param(9.81, unit='m/s^2', doc='traction limit, Appendix B: 1 g',
                                  range=(0.1, 100.0))

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            ok = np.isfinite(v) and (v >= 0.0 if f.name in _MAY_BE_ZERO else v > 0.0)
            if not ok:
                bound = '>= 0' if f.name in _MAY_BE_ZERO else '> 0'
                raise ConfigError(f'{f.name} must be finite and {bound}, got {v!r}; '
                                  'fix the vehicle parameter file (params/vehicle.yaml)')

    @property
    def wheelbase_m(self) -> float:
        """L = a + b [m]."""
        return self.cg_to_front_axle_m + self.cg_to_rear_axle_m


#: Table A.6.2, the vehicle of chapters 3-5 (random-road experiments).
TABLE_A62_VEHICLE = VehicleParams()

#: Table A.6.1, the neutral-steer vehicle of the chapter-2 180-degree curve tests.
TABLE_A61_VEHICLE = VehicleParams(cg_to_front_axle_m=1.31, cg_to_rear_axle_m=1.31,
                                  yaw_inertia_kgm2=2550.0)

DEFAULT_VEHICLE = TABLE_A62_VEHICLE


def _check_speed(speed_mps: float) -> None:
    if not (np.isfinite(speed_mps) and speed_mps > 0.0):
        raise ConfigError(f'speed_mps must be finite and > 0, got {speed_mps!r}; the '
                          'bicycle model is singular at standstill, start at speed')


def bicycle_matrices(speed_mps: float, params: VehicleParams = DEFAULT_VEHICLE,
                     ) -> tuple[FloatArray, FloatArray]:
    """Continuous bicycle model ``x' = A x + B delta`` (eqs. 3.2-3.5).

    Parameters
    ----------
    speed_mps : float
        Forward speed U [m/s], > 0.
    params : VehicleParams, optional
        Vehicle parameters.

    Returns
    -------
    A : (4, 4) ndarray
        For ``x = [v, omega, y, theta]`` in [m/s, rad/s, m, rad].
    B : (4, 1) ndarray
        For ``delta``, the steering-wheel angle [rad] (B carries 1/K_sw, eq. 2.1).

    Raises
    ------
    ConfigError
        If `speed_mps` is not > 0.

    References
    ----------
    Odhams (2006) eq. 3.5; the same formulation as Cole et al. (2006).
    """
    _check_speed(speed_mps)
    U, p = speed_mps, params
    Cf, Cr = p.cornering_stiffness_front_npr, p.cornering_stiffness_rear_npr
    a, b, M, Iz = p.cg_to_front_axle_m, p.cg_to_rear_axle_m, p.mass_kg, p.yaw_inertia_kgm2
    A = np.array([
        [-(Cf + Cr) / (M * U), -(a * Cf - b * Cr) / (M * U) - U, 0.0, 0.0],
        [-(a * Cf - b * Cr) / (Iz * U), -(a * a * Cf + b * b * Cr) / (Iz * U), 0.0, 0.0],
        [1.0, 0.0, 0.0, U],
        [0.0, 1.0, 0.0, 0.0]])
    B = np.array([[Cf / M], [a * Cf / Iz], [0.0], [0.0]]) / p.steering_ratio
    return A, B


def steady_yaw_rate_gain(speed_mps: float, params: VehicleParams = DEFAULT_VEHICLE) -> float:
    """Steady-state yaw rate per steering-wheel angle of the 2DOF model [1/s].

    Parameters
    ----------
    speed_mps : float
        Forward speed U [m/s], > 0.
    params : VehicleParams, optional
        Vehicle parameters.

    Returns
    -------
    float
        ``omega / delta`` at steady state, ``-(A_vv^-1 B_v)[1]`` of eq. 3.5 [rad/s/rad].
    """
    A, B = bicycle_matrices(speed_mps, params)
    return float(-np.linalg.solve(A[:2, :2], B[:2, 0])[1])


def discretize_zoh(A: npt.ArrayLike, B: npt.ArrayLike, sample_period_s: float,
                   ) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretisation, what MATLAB ``c2d(sys, T, 'zoh')`` does.

    Parameters
    ----------
    A : (n, n) array_like
        Continuous state matrix.
    B : (n, m) array_like
        Continuous input matrix.
    sample_period_s : float
        T [s], > 0.

    Returns
    -------
    Ad : (n, n) ndarray
        ``expm(A T)``.
    Bd : (n, m) ndarray
        ``int_0^T expm(A s) ds B``.

    Raises
    ------
    ConfigError
        If `sample_period_s` is not > 0 or the shapes do not match.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    if not (np.isfinite(sample_period_s) and sample_period_s > 0.0):
        raise ConfigError(f'sample_period_s must be > 0, got {sample_period_s!r}')
    if A.shape[0] != A.shape[1]:
        raise ConfigError(f'A must be square, got shape {A.shape}')
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A * sample_period_s
    block[:n, n:] = B * sample_period_s
    # on first use: scipy.linalg loads in ~0.3 s, and every node imports this module
    from scipy.linalg import expm

    e = expm(block)
    return e[:n, :n], e[:n, n:]
