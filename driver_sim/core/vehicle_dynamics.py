# SPDX-License-Identifier: Apache-2.0
"""Fixed-step vehicle integration at any rate: lateral (eq. 3.4), position (eq. 3.27), App. B.

State ``[x_m, y_m, yaw_rad, lateral_velocity_mps, yaw_rate_radps, speed_mps, *filter]``
(``conventions.SIM_STATE_FIELDS`` plus the states of an optional steering filter, e.g. the
NMS of eq. 3.37 when it is simulated inside the plant). Position follows eq. 3.27::

    x' = U cos(theta) - v sin(theta)        y' = U sin(theta) + v cos(theta)

Two schemes, both exact for a steering input held constant over the step (what a 500 Hz
CAN wheel or a 20 Hz virtual driver gives):

* fixed speed (the chapter-3/5 experiments): the linear part ``[v, omega, theta,
  filter]`` is advanced by its exact zero-order-hold transition (as ``c2d``) and the
  position by Simpson's rule on the exact mid-step state (error O(h^5) per step), so a
  run at 20 Hz and one at 500 Hz visit the same states at common instants;
* variable speed (Appendix B pedals): classical RK4 on the full nonlinear equations,
  with the lateral model relaxed to a kinematic one below 1 m/s where eq. 3.5 is
  singular.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from driver_sim.core.longitudinal_model import longitudinal_accel_mps2
from driver_sim.core.vehicle_model import (
    DEFAULT_VEHICLE,
    VehicleParams,
    bicycle_matrices,
    discretize_zoh,
)
from driver_sim.errors import ConfigError

__all__ = ['KINEMATIC_BELOW_MPS', 'SteerFilter', 'VehicleIntegrator', 'initial_state']

FloatArray = npt.NDArray[np.float64]
#: (A, B, C, D) of a SISO filter between the held input and the steering-wheel angle.
SteerFilter = tuple[FloatArray, FloatArray, FloatArray, FloatArray]

#: Below this speed the lateral model is kinematic (eq. 3.5 has 1/U terms).
KINEMATIC_BELOW_MPS = 1.0
_KINEMATIC_TAU_S = 0.05


def initial_state(*, speed_mps: float, x_m: float = 0.0, y_m: float = 0.0,
                  yaw_rad: float = 0.0, filter_states: int = 0) -> FloatArray:
    """A state vector at rest laterally.

    Parameters
    ----------
    speed_mps : float
        Forward speed U [m/s].
    x_m, y_m, yaw_rad : float, optional
        Pose.
    filter_states : int, optional
        Number of steering-filter states to append (zeros).

    Returns
    -------
    ndarray
        ``[x, y, yaw, 0, 0, U, 0...]``.
    """
    return np.concatenate(([x_m, y_m, yaw_rad, 0.0, 0.0, speed_mps], np.zeros(filter_states)))


class VehicleIntegrator:
    """Advance the vehicle by one fixed step ``h``.

    Parameters
    ----------
    params : VehicleParams
        Vehicle.
    step_s : float
        h [s] (0.002 for the 500 Hz simulator loop, T for offline runs).
    speed_mps : float, optional
        Fixed forward speed; None for the variable-speed (pedal) model.
    steer_filter : (A, B, C, D), optional
        Filter between the held input and the wheel angle (the NMS N(s) of eq. 3.37);
        its states are appended to the state vector.
    """

    def __init__(self, params: VehicleParams = DEFAULT_VEHICLE, step_s: float = 0.002, *,
                 speed_mps: float | None = None,
                 steer_filter: SteerFilter | None = None) -> None:
        if not (np.isfinite(step_s) and step_s > 0.0):
            raise ConfigError(f'step_s must be > 0, got {step_s!r}; set step_s (the '
                              'vehicle integration period) e.g. to 0.002 for 500 Hz')
        self.params, self.step_s, self.speed_mps = params, float(step_s), speed_mps
        self._filter = steer_filter
        self.filter_states = 0 if steer_filter is None else steer_filter[0].shape[0]
        self.state_size = 6 + self.filter_states
        self._fast: tuple[tuple[float, ...], ...] | None = None
        if speed_mps is not None:
            A, B = self._linear(float(speed_mps))
            self._full = discretize_zoh(A, B, self.step_s)
            self._half = discretize_zoh(A, B, 0.5 * self.step_s)
            if steer_filter is None:   # plain floats: ~10x faster than 3x3 numpy products
                self._fast = tuple(tuple(float(v) for v in np.hstack(m).ravel())
                                   for m in (self._full, self._half))

    def _linear(self, speed: float) -> tuple[FloatArray, FloatArray]:
        """Linear part for ``[v, omega, theta, filter...]``; inputs [held, offset]."""
        Av, Bv = bicycle_matrices(speed, self.params)
        nf = self.filter_states
        n = 3 + nf
        A = np.zeros((n, n))
        B = np.zeros((n, 2))
        A[:2, :2] = Av[:2, :2]
        A[2, 1] = 1.0
        B[:2, 1] = Bv[:2, 0]
        if self._filter is None:
            B[:2, 0] = Bv[:2, 0]
        else:
            Af, Bf, Cf, Df = self._filter
            A[3:, 3:] = Af
            B[3:, 0] = Bf[:, 0]
            A[:2, 3:] = np.outer(Bv[:2, 0], Cf[0])
            B[:2, 0] = Bv[:2, 0] * Df[0, 0]
        return A, B

    def steer_angle(self, state: FloatArray, held_input: float) -> float:
        """The steering-wheel angle the vehicle sees for `held_input` in `state` [rad]."""
        if self._filter is None:
            return float(held_input)
        _, _, Cf, Df = self._filter
        return float(Cf[0] @ state[6:] + Df[0, 0] * held_input)

    def step(self, state: FloatArray, held_input: float, throttle: float = 0.0, *,
             steer_offset: float = 0.0) -> FloatArray:
        """Return the state one step later.

        Parameters
        ----------
        state : (6 + nf,) ndarray
            Current state.
        held_input : float
            Steering-wheel angle [rad] (or the filter input), held over the step.
        throttle : float, optional
            phi in [-1, 1], ignored at fixed speed.
        steer_offset : float, optional
            Added to the wheel angle after the steering filter [rad], held over the step.

        Returns
        -------
        ndarray
            The new state (a new array).
        """
        if self.speed_mps is not None:
            return self._step_zoh(state, float(held_input), float(steer_offset))
        return self._step_rk4(state, float(held_input), float(throttle), float(steer_offset))

    def _step_zoh(self, state: FloatArray, u: float, offset: float) -> FloatArray:
        if self._fast is not None:
            return self._step_zoh_fast(state, u, offset)
        lin = np.concatenate((state[3:5], state[2:3], state[6:]))
        (Ad, Bd), (Ah, Bh) = self._full, self._half
        inp = np.array([u, offset])
        mid = Ah @ lin + Bh @ inp
        end = Ad @ lin + Bd @ inp
        U, h = float(self.speed_mps), self.step_s   # type: ignore[arg-type]

        def vel(v: float, yaw: float) -> tuple[float, float]:
            c, s = np.cos(yaw), np.sin(yaw)
            return U * c - v * s, U * s + v * c

        v0x, v0y = vel(lin[0], lin[2])
        vmx, vmy = vel(mid[0], mid[2])
        v1x, v1y = vel(end[0], end[2])
        out = np.empty_like(state)
        out[0] = state[0] + h / 6.0 * (v0x + 4.0 * vmx + v1x)
        out[1] = state[1] + h / 6.0 * (v0y + 4.0 * vmy + v1y)
        out[2] = end[2]
        out[3:5] = end[:2]
        out[5] = U
        out[6:] = end[3:]
        return out

    def _step_zoh_fast(self, state: FloatArray, u: float, offset: float) -> FloatArray:
        """`_step_zoh` for ``[v, omega, theta]`` only, in scalar arithmetic."""
        assert self._fast is not None
        full, half = self._fast
        x0, y0, th0, v0, r0 = (float(state[i]) for i in range(5))
        U, h = float(self.speed_mps), self.step_s   # type: ignore[arg-type]

        def advance(m: tuple[float, ...]) -> tuple[float, float, float]:
            # rows of [Ad | Bd] for the states [v, omega, theta] and inputs [u, offset]
            return (m[0] * v0 + m[1] * r0 + m[2] * th0 + m[3] * u + m[4] * offset,
                    m[5] * v0 + m[6] * r0 + m[7] * th0 + m[8] * u + m[9] * offset,
                    m[10] * v0 + m[11] * r0 + m[12] * th0 + m[13] * u + m[14] * offset)

        vm, _, thm = advance(half)
        v1, r1, th1 = advance(full)
        c0, s0 = math.cos(th0), math.sin(th0)
        cm, sm = math.cos(thm), math.sin(thm)
        c1, s1 = math.cos(th1), math.sin(th1)
        out = np.empty_like(state)   # Simpson on eq. 3.27
        out[0] = x0 + h / 6.0 * ((U * c0 - v0 * s0) + 4.0 * (U * cm - vm * sm)
                                 + (U * c1 - v1 * s1))
        out[1] = y0 + h / 6.0 * ((U * s0 + v0 * c0) + 4.0 * (U * sm + vm * cm)
                                 + (U * s1 + v1 * c1))
        out[2], out[3], out[4], out[5] = th1, v1, r1, U
        return out

    def derivative(self, state: FloatArray, held_input: float, throttle: float,
                   steer_offset: float = 0.0) -> FloatArray:
        """Time derivative of the full nonlinear state (variable speed)."""
        p = self.params
        x_dot = np.zeros_like(state)
        yaw, v, r, U = state[2], state[3], state[4], max(float(state[5]), 0.0)
        delta = self.steer_angle(state, held_input) + steer_offset
        if self._filter is not None:
            Af, Bf, _, _ = self._filter
            x_dot[6:] = Af @ state[6:] + Bf[:, 0] * held_input
        x_dot[0] = U * np.cos(yaw) - v * np.sin(yaw)
        x_dot[1] = U * np.sin(yaw) + v * np.cos(yaw)
        x_dot[2] = r
        if U >= KINEMATIC_BELOW_MPS:
            A, B = bicycle_matrices(U, p)
            x_dot[3] = A[0, 0] * v + A[0, 1] * r + B[0, 0] * delta
            x_dot[4] = A[1, 0] * v + A[1, 1] * r + B[1, 0] * delta
        else:
            r_kin = U * delta / (p.steering_ratio * p.wheelbase_m)
            x_dot[3] = -v / _KINEMATIC_TAU_S
            x_dot[4] = (r_kin - r) / _KINEMATIC_TAU_S
        x_dot[5] = longitudinal_accel_mps2(U, throttle, p)
        return x_dot

    def _step_rk4(self, state: FloatArray, u: float, throttle: float,
                  offset: float) -> FloatArray:
        h = self.step_s

        def f(s: FloatArray) -> FloatArray:
            return self.derivative(s, u, throttle, offset)

        k1 = f(state)
        k2 = f(state + 0.5 * h * k1)
        k3 = f(state + 0.5 * h * k2)
        k4 = f(state + h * k3)
        out = state + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out[5] = max(out[5], 0.0)
        return np.asarray(out)
