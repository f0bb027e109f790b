# SPDX-License-Identifier: Apache-2.0
"""Closed-loop stability of a driver on the vehicle, Odhams (2006) sections 3.4.3-3.4.7.

The loop of Figures 3.25-3.33 linearised about the straight road (y_r = 0, small
angles, so ``y_pi = -(y + i U T theta)`` in eq. 3.33) is a linear discrete system at T.
Its state is ``[plant | loop delay line (N_tau) | G_IV register (N_d) | driver NMS (2)]``
and its matrix is assembled column by column from the same update the simulation uses;
the loop is stable when every eigenvalue is inside the unit circle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from driver_sim.core.lqr_preview import DriverGains
from driver_sim.core.nms import nms_lead_state_space
from driver_sim.core.vehicle_model import (
    DEFAULT_VEHICLE,
    VehicleParams,
    bicycle_matrices,
    discretize_zoh,
)
from driver_sim.errors import ConfigError

__all__ = ['ClosedLoopSystem', 'Stability', 'closed_loop_matrix', 'closed_loop_stability',
           'closed_loop_system']

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Stability:
    """Closed-loop stability verdict.

    Attributes
    ----------
    stable : bool
        All closed-loop eigenvalues strictly inside the unit circle.
    spectral_radius : float
        Largest eigenvalue magnitude [-].
    loop_delay_steps : int
        N_tau used.
    nms_coupling : str
        ``'held'`` or ``'continuous'``.
    """

    stable: bool
    spectral_radius: float
    loop_delay_steps: int
    nms_coupling: str


@dataclass(frozen=True, slots=True)
class ClosedLoopSystem:
    """The driver-vehicle loop as a linear discrete system at T, with its inputs.

    ``z(k+1) = A z(k) + B_road r(k) + b_curvature kappa(k) + b_noise eta(k)``, where
    ``r = [y_r0 .. y_rn]`` is the road's own offset at the preview points (zero on a
    straight: ``y_pi = y_ri - y - i U T theta``, eq. 3.16), ``kappa`` the road curvature
    over the step (the intrinsic heading error obeys ``theta' = omega - U kappa``) and eta
    the driver noise where the model takes it (`lqr_driver`). The plant's y and theta are
    the lateral and heading errors relative to the road (intrinsic coordinates, small
    errors).

    Attributes
    ----------
    A : (N, N) ndarray
        State matrix (what `closed_loop_matrix` returns).
    B_road : (N, n_p + 1) ndarray
        Input matrix of the road offsets r [m].
    b_curvature : (N,) ndarray
        Input of the curvature [1/m].
    b_noise : (N,) ndarray
        Input of the noise eta [rad].
    i_y, i_theta : int
        Where the lateral error y [m] and heading error theta [rad] are in z.
    """

    A: FloatArray
    B_road: FloatArray
    b_curvature: FloatArray
    b_noise: FloatArray
    i_y: int
    i_theta: int


def closed_loop_system(gains: DriverGains, *, loop_delay_steps: int = 0,
                       vehicle: VehicleParams = DEFAULT_VEHICLE,
                       nms_coupling: str = 'continuous',
                       noise_entry: str = 'steer') -> ClosedLoopSystem:
    """Driver plus vehicle as a linear discrete system with road, curvature and noise inputs.

    Parameters
    ----------
    gains : DriverGains
        The driver's controller (its model decides the register and NMS).
    loop_delay_steps : int, optional
        N_tau, whole steps of delay between controller and action.
    vehicle : VehicleParams, optional
        The vehicle actually driven.
    nms_coupling : {'continuous', 'held'}, optional
        NMS simulated in the plant (eq. 3.37) or by the driver with held samples.
    noise_entry : {'steer', 'nms_input'}, optional
        Where eta enters an NMS model (``VirtualDriverParams.resolved_noise_entry``);
        without an NMS it is added to the steer (the G_IV register's input).

    Returns
    -------
    ClosedLoopSystem
        Matrices assembled column by column from the update `lqr_driver` performs.
    """
    if nms_coupling not in ('continuous', 'held'):
        raise ConfigError(f'unknown nms_coupling {nms_coupling!r}; valid: continuous, held')
    if noise_entry not in ('steer', 'nms_input'):
        raise ConfigError(f'unknown noise_entry {noise_entry!r}; valid: steer, nms_input')
    if loop_delay_steps < 0:
        raise ConfigError(f'loop_delay_steps must be >= 0, got {loop_delay_steps!r}')
    p = gains.params
    U, T = gains.speed_mps, p.sample_period_s
    A, B = bicycle_matrices(U, vehicle)
    has_nms, in_plant = p.has_nms, p.has_nms and nms_coupling == 'continuous'
    at_steer = noise_entry == 'steer' or not has_nms
    if has_nms:
        An, Bn, Cn, Dn = nms_lead_state_space(p.nms)
    # continuous plant inputs: [held, steer offset after the NMS, curvature]
    if in_plant:   # eq. 3.37: [delta, delta_dot, v, omega, y, theta] driven by delta_nms
        Ac = np.zeros((6, 6))
        Ac[:2, :2] = An
        Ac[2:, 2:] = A
        Ac[2:, :2] = np.outer(B[:, 0], Cn[0])
        Bc = np.zeros((6, 3))
        Bc[:2, 0] = Bn[:, 0]
        Bc[2:, 0] = B[:, 0] * Dn[0, 0]
        Bc[2:, 1] = B[:, 0]
        i_v = 2
    else:
        Ac, Bc = A, np.column_stack([B[:, 0], B[:, 0], np.zeros(4)])
        i_v = 0
    Bc[i_v + 3, 2] = -U                      # theta' = omega - U kappa
    Ap, Bp = discretize_zoh(Ac, Bc, T)
    if has_nms and not in_plant:
        AnD, BnD = discretize_zoh(An, Bn, T)
    n_p = p.preview_points
    k_p = gains.preview_gains
    k_y = float(k_p.sum())                                  # from y_pi = -(y + i U T theta)
    k_th = float(U * T * (np.arange(n_p + 1) * k_p).sum())
    nd = int(p.delay_states) if p.model == 'G_IV' else 0
    n_plant, nt = Ap.shape[0], int(loop_delay_steps)
    n_drv_nms = 2 if has_nms and not in_plant else 0
    n = n_plant + nt + nd + n_drv_nms
    o_d, o_r, o_n = n_plant, n_plant + nt, n_plant + nt + nd

    def step(z: FloatArray, road: FloatArray, kappa: float, eta: float) -> FloatArray:
        plant = z[:n_plant]
        v, om, y, th = plant[i_v:i_v + 4]
        nms_x = plant[:2] if in_plant else z[o_n:o_n + 2]
        values = {'v': v, 'omega': om, 'delta': nms_x[0] if has_nms else 0.0,
                  'delta_dot': nms_x[1] if has_nms else 0.0}
        for i in range(nd):
            values[f'delta_{i + 1}'] = z[o_r + i]
        u = -float(gains.feedback_gains @ np.array([values[name]
                                                    for name in gains.feedback_names]))
        u += k_y * y + k_th * th - float(k_p @ road)
        delay = z[o_d:o_d + nt]
        u_d = float(delay[-1]) if nt else u
        out = np.zeros(n)
        if nt:
            out[o_d + 1:o_d + nt] = delay[:-1]
            out[o_d] = u
        offset = 0.0
        if nd:
            held = float(z[o_r])
            out[o_r:o_r + nd - 1] = z[o_r + 1:o_r + nd]
            out[o_r + nd - 1] = u_d + eta
        elif has_nms and not in_plant:
            d_nms = u_d + (0.0 if at_steer else eta)
            held = float(Cn[0] @ nms_x + Dn[0, 0] * d_nms) + (eta if at_steer else 0.0)
            out[o_n:o_n + 2] = AnD @ nms_x + BnD[:, 0] * d_nms
        elif in_plant:
            held = u_d + (0.0 if at_steer else eta)
            offset = eta if at_steer else 0.0
        else:
            held = u_d + eta
        out[:n_plant] = Ap @ plant + Bp @ np.array([held, offset, kappa])
        return out

    zero_road, zero_z = np.zeros(n_p + 1), np.zeros(n)
    A_cl = np.column_stack([step(col, zero_road, 0.0, 0.0) for col in np.eye(n)])
    B_road = np.column_stack([step(zero_z, col, 0.0, 0.0) for col in np.eye(n_p + 1)])
    return ClosedLoopSystem(A_cl, B_road, step(zero_z, zero_road, 1.0, 0.0),
                            step(zero_z, zero_road, 0.0, 1.0), i_v + 2, i_v + 3)


def closed_loop_matrix(gains: DriverGains, *, loop_delay_steps: int = 0,
                       vehicle: VehicleParams = DEFAULT_VEHICLE,
                       nms_coupling: str = 'continuous') -> FloatArray:
    """Closed-loop state matrix of driver plus vehicle on a straight road.

    Parameters
    ----------
    gains : DriverGains
        The driver's controller (its model decides the register and NMS).
    loop_delay_steps : int, optional
        N_tau, whole steps of delay between controller and action.
    vehicle : VehicleParams, optional
        The vehicle actually driven.
    nms_coupling : {'continuous', 'held'}, optional
        NMS simulated in the plant (eq. 3.37) or by the driver with held samples.

    Returns
    -------
    (N, N) ndarray
        ``z(k+1) = A_cl z(k)`` (`closed_loop_system`'s A).
    """
    return closed_loop_system(gains, loop_delay_steps=loop_delay_steps, vehicle=vehicle,
                              nms_coupling=nms_coupling).A


def closed_loop_stability(gains: DriverGains, *, loop_delay_steps: int = 0,
                          vehicle: VehicleParams = DEFAULT_VEHICLE,
                          nms_coupling: str = 'continuous') -> Stability:
    """Is the driver-vehicle loop stable? (Section 3.4.)

    Parameters
    ----------
    gains : DriverGains
        The driver's controller.
    loop_delay_steps : int, optional
        N_tau.
    vehicle : VehicleParams, optional
        The vehicle actually driven.
    nms_coupling : {'continuous', 'held'}, optional
        See `closed_loop_matrix`.

    Returns
    -------
    Stability
        Verdict and spectral radius.
    """
    A = closed_loop_matrix(gains, loop_delay_steps=loop_delay_steps, vehicle=vehicle,
                           nms_coupling=nms_coupling)
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    return Stability(rho < 1.0 - 1e-9, rho, int(loop_delay_steps), nms_coupling)
