# SPDX-License-Identifier: Apache-2.0
"""The wheel device's mechanics: column inertia, motor torque and a driver's hand.

The column obeys (Odhams 2006, section 2.1.4, with the inertia J the thesis leaves out)::

    J delta'' = T_motor + T_hand - b delta' - k delta - T_f sign(delta')

with the motor applying the torque the host demands (``-(K_col delta + lambda_col delta')``
from vehicle_dynamics makes the closed loop ``J delta'' + lambda delta' + K delta = T_hand``),
b and k the device's own viscous friction and spring (0 on a direct-drive wheel) and T_f
Coulomb friction. The hand is one of

``none``    hands off: T_hand = 0;
``torque``  a scripted hand torque (step or sine of ``amplitude`` N m);
``angle``   a scripted target angle (step or sine of ``amplitude`` rad), held by the PD(I)
            hand below;
``track``   a target angle delta_t given from outside (a virtual driver's steer command),
            held by ``T_hand = K_p e + K_d (delta_t' - delta') + K_i int(e)`` with
            ``e = delta_t - delta``, saturated at ``max_torque_nm``.

`column_step_response` is the closed form of ``J x'' + c x' + k x = T`` from rest, to test
the emulator, the bridge and the vehicle's force feedback against; `fit_loop_delay_s` reads
off a device trace how late the force feedback came back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from driver_sim.core.param_meta import param
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
from driver_sim.errors import ConfigError

__all__ = [
    'HAND_MODES',
    'HAND_PROFILES',
    'ColumnParams',
    'HandParams',
    'WheelEmulator',
    'column_step_response',
    'fit_loop_delay_s',
    'hand_profile',
]

HAND_MODES = ('none', 'torque', 'angle', 'track')
HAND_PROFILES = ('step', 'sine')


@dataclass(frozen=True, slots=True)
class ColumnParams:
    """Mechanics of the emulated wheel.

    Attributes
    ----------
    inertia_kgm2 : float
        J [kg m^2], > 0 (VehicleParams.column_inertia_kgm2, 0.04).
    damping_nms_per_rad : float
        b, the device's own viscous friction [N m s/rad], >= 0.
    stiffness_nm_per_rad : float
        k, a mechanical centring spring [N m/rad], >= 0 (none on a motor wheel).
    friction_nm : float
        T_f, Coulomb friction [N m], >= 0.
    max_angle_rad : float
        End stops at +-this [rad] (450 deg).
    """

    inertia_kgm2: float = param(DEFAULT_VEHICLE.column_inertia_kgm2, unit='kg m^2',
                                doc='J (vehicle.yaml column_inertia_kgm2)', range=(1e-4, 10.0))
    damping_nms_per_rad: float = param(0.0, unit='N m s/rad', doc='device viscous friction b',
                                       range=(0.0, 100.0))
    stiffness_nm_per_rad: float = param(0.0, unit='N m/rad', doc='mechanical centring spring '
                                        'k', range=(0.0, 1000.0))
    friction_nm: float = param(0.0, unit='N m', doc='Coulomb friction', range=(0.0, 100.0))
    max_angle_rad: float = param(2.5 * math.pi, unit='rad', doc='end stops',
                                 range=(0.1, 50.0))

    def __post_init__(self) -> None:
        if not (math.isfinite(self.inertia_kgm2) and self.inertia_kgm2 > 0.0):
            raise ConfigError(f'inertia_kgm2 must be > 0, got {self.inertia_kgm2!r}; the '
                              'emulator needs the column inertia (params/vehicle.yaml '
                              'column_inertia_kgm2)')
        for name in ('damping_nms_per_rad', 'stiffness_nm_per_rad', 'friction_nm'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f'{name} must be finite and >= 0, got {v!r}')
        if not self.max_angle_rad > 0.0:
            raise ConfigError(f'max_angle_rad must be > 0, got {self.max_angle_rad!r}')


@dataclass(frozen=True, slots=True)
class HandParams:
    """The emulated driver's hand (see the module docstring).

    Attributes
    ----------
    mode : str
        One of HAND_MODES.
    stiffness_nm_per_rad, damping_nms_per_rad : float
        K_p [N m/rad], K_d [N m s/rad] of the PD hand, >= 0.
    integral_nm_per_rads : float
        K_i [N m/(rad s)], >= 0; removes the offset the motor's spring leaves.
    max_torque_nm : float
        |T_hand| limit [N m], > 0.
    profile : str
        ``step`` or ``sine`` (modes torque and angle).
    amplitude : float
        [N m] in mode torque, [rad] in mode angle.
    frequency_hz : float
        Of the sine [Hz], >= 0.
    start_s : float
        Profile start, device time [s], >= 0.
    """

    mode: str = param('none', unit='', doc='hand mode', choices=HAND_MODES)
    stiffness_nm_per_rad: float = param(60.0, unit='N m/rad', doc='K_p', range=(0.0, 1e4))
    damping_nms_per_rad: float = param(2.0, unit='N m s/rad', doc='K_d', range=(0.0, 1e3))
    integral_nm_per_rads: float = param(100.0, unit='N m/(rad s)', doc='K_i',
                                        range=(0.0, 1e5))
    max_torque_nm: float = param(20.0, unit='N m', doc='|T_hand|', range=(0.01, 1000.0))
    profile: str = param('step', unit='', doc='profile (torque, angle modes)',
                         choices=HAND_PROFILES)
    amplitude: float = param(0.0, unit='N m or rad', doc='amplitude: [N m] (torque) or [rad] '
                             '(angle)', range=(-100.0, 100.0))
    frequency_hz: float = param(0.5, unit='Hz', doc='sine frequency', range=(0.0, 100.0))
    start_s: float = param(0.0, unit='s', doc='profile start, device time', range=(0.0, 1e6))

    def __post_init__(self) -> None:
        if self.mode not in HAND_MODES:
            raise ConfigError(f'hand mode must be one of {", ".join(HAND_MODES)}, got '
                              f'{self.mode!r}')
        if self.profile not in HAND_PROFILES:
            raise ConfigError(f'hand profile must be one of {", ".join(HAND_PROFILES)}, got '
                              f'{self.profile!r}')
        for name in ('stiffness_nm_per_rad', 'damping_nms_per_rad', 'integral_nm_per_rads',
                     'frequency_hz', 'start_s'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f'hand {name} must be finite and >= 0, got {v!r}')
        if not (math.isfinite(self.amplitude) and self.max_torque_nm > 0.0):
            raise ConfigError(f'hand amplitude must be finite and max_torque_nm > 0, got '
                              f'{self.amplitude!r}, {self.max_torque_nm!r}')


def hand_profile(hand: HandParams, t_s: float) -> tuple[float, float]:
    """The scripted profile and its time derivative at device time `t_s`.

    Parameters
    ----------
    hand : HandParams
        Profile, amplitude, frequency and start.
    t_s : float
        Device time [s].

    Returns
    -------
    value : float
        ``amplitude`` (step) or ``amplitude sin(2 pi f (t - start))`` (sine) after the
        start, 0 before it.
    derivative : float
        Its time derivative (0 for the step).
    """
    tau = t_s - hand.start_s
    if tau < 0.0:
        return 0.0, 0.0
    if hand.profile == 'step':
        return hand.amplitude, 0.0
    w = 2.0 * math.pi * hand.frequency_hz
    return hand.amplitude * math.sin(w * tau), hand.amplitude * w * math.cos(w * tau)


class WheelEmulator:
    """Integrate the column with the hand, substeps of semi-implicit Euler.

    Parameters
    ----------
    column : ColumnParams
        Mechanics.
    hand : HandParams
        The hand.
    max_substep_s : float, optional
        Longest integration substep [s]; the hand's PD is stiff, keep it well below
        ``2 sqrt(J / K_p)``.

    Attributes
    ----------
    t_s, angle_rad, rate_radps : float
        Device time and column state.
    hand_torque_nm, motor_torque_nm : float
        Torques of the last substep.
    """

    def __init__(self, column: ColumnParams, hand: HandParams, *,
                 max_substep_s: float = 2.5e-4) -> None:
        self.column, self.hand = column, hand
        self.max_substep_s = float(max_substep_s)
        self.t_s = self.angle_rad = self.rate_radps = 0.0
        self.hand_torque_nm = self.motor_torque_nm = 0.0
        self._target = (0.0, 0.0)
        self._integral = 0.0

    def set_target(self, angle_rad: float, rate_radps: float = 0.0) -> None:
        """The angle the hand holds in mode ``track``."""
        if math.isfinite(angle_rad) and math.isfinite(rate_radps):
            self._target = (float(angle_rad), float(rate_radps))

    def _hand(self, dt: float) -> float:
        h = self.hand
        if h.mode == 'none':
            return 0.0
        if h.mode == 'torque':
            return hand_profile(h, self.t_s)[0]
        target, target_rate = (hand_profile(h, self.t_s) if h.mode == 'angle'
                               else self._target)
        err = target - self.angle_rad
        raw = (h.stiffness_nm_per_rad * err + h.damping_nms_per_rad
               * (target_rate - self.rate_radps) + h.integral_nm_per_rads * self._integral)
        if abs(raw) < h.max_torque_nm:      # no wind-up while saturated
            self._integral += err * dt
        return max(-h.max_torque_nm, min(h.max_torque_nm, raw))

    def step(self, dt_s: float, motor_torque_nm: float) -> None:
        """Advance by `dt_s` with the motor torque held (zero-order hold).

        Parameters
        ----------
        dt_s : float
            Time step [s], >= 0.
        motor_torque_nm : float
            T_motor over the step [N m].
        """
        if not dt_s > 0.0:
            return
        c = self.column
        n = max(1, math.ceil(dt_s / self.max_substep_s - 1e-9))
        h = dt_s / n
        motor = float(motor_torque_nm) if math.isfinite(motor_torque_nm) else 0.0
        self.motor_torque_nm = motor
        for _ in range(n):
            hand = self._hand(h)
            net = (motor + hand - c.damping_nms_per_rad * self.rate_radps
                   - c.stiffness_nm_per_rad * self.angle_rad)
            rate = self.rate_radps
            if c.friction_nm > 0.0:
                if rate == 0.0 and abs(net) <= c.friction_nm:
                    net = 0.0                                  # sticks
                else:
                    net -= math.copysign(c.friction_nm, rate if rate != 0.0 else net)
            new_rate = rate + h * net / c.inertia_kgm2
            if c.friction_nm > 0.0 and rate != 0.0 and new_rate * rate < 0.0:
                new_rate = 0.0                                 # friction stops, not reverses
            self.rate_radps = new_rate
            self.angle_rad += h * new_rate
            if abs(self.angle_rad) > c.max_angle_rad:          # end stop
                self.angle_rad = math.copysign(c.max_angle_rad, self.angle_rad)
                if self.rate_radps * self.angle_rad > 0.0:
                    self.rate_radps = 0.0
            self.t_s += h
            self.hand_torque_nm = hand


def column_step_response(t_s: npt.ArrayLike, *, torque_nm: float, inertia_kgm2: float,
                         damping_nms_per_rad: float, stiffness_nm_per_rad: float,
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form response of ``J x'' + c x' + k x = T`` to a torque step at t = 0 from rest.

    Parameters
    ----------
    t_s : (n,) array_like
        Times since the step [s], >= 0.
    torque_nm : float
        T [N m].
    inertia_kgm2 : float
        J [kg m^2], > 0.
    damping_nms_per_rad : float
        c [N m s/rad], >= 0 (lambda_col in closed loop).
    stiffness_nm_per_rad : float
        k [N m/rad], >= 0 (K_col in closed loop).

    Returns
    -------
    angle : (n,) ndarray
        x(t) [rad].
    rate : (n,) ndarray
        x'(t) [rad/s].

    Raises
    ------
    ConfigError
        If J <= 0 or c, k < 0.
    """
    t = np.maximum(np.asarray(t_s, dtype=float), 0.0)
    j, c, k, tq = inertia_kgm2, damping_nms_per_rad, stiffness_nm_per_rad, torque_nm
    if not (j > 0.0 and c >= 0.0 and k >= 0.0):
        raise ConfigError(f'need J > 0, c >= 0, k >= 0; got J={j!r}, c={c!r}, k={k!r}')
    if k == 0.0:
        if c == 0.0:
            return tq * t**2 / (2.0 * j), tq * t / j
        a = c / j
        return tq / c * (t - (1.0 - np.exp(-a * t)) / a), tq / c * (1.0 - np.exp(-a * t))
    wn = math.sqrt(k / j)
    zeta = c / (2.0 * math.sqrt(k * j))
    x_ss = tq / k
    if zeta < 1.0 - 1e-9:
        wd = wn * math.sqrt(1.0 - zeta**2)
        e = np.exp(-zeta * wn * t)
        angle = x_ss * (1.0 - e * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))
        rate = x_ss * e * (wn**2 / wd) * np.sin(wd * t)
    elif zeta <= 1.0 + 1e-9:
        e = np.exp(-wn * t)
        angle = x_ss * (1.0 - e * (1.0 + wn * t))
        rate = x_ss * wn**2 * t * e
    else:
        s = math.sqrt(zeta**2 - 1.0)
        r1, r2 = -wn * (zeta - s), -wn * (zeta + s)
        angle = x_ss * (1.0 + (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r1 - r2))
        rate = x_ss * r1 * r2 * (np.exp(r1 * t) - np.exp(r2 * t)) / (r1 - r2)
    return angle, rate


def fit_loop_delay_s(t_s: npt.ArrayLike, angle_rad: npt.ArrayLike, rate_radps: npt.ArrayLike,
                     motor_torque_nm: npt.ArrayLike, *, stiffness_nm_per_rad: float,
                     damping_nms_per_rad: float, max_lag: int = 300) -> float:
    """The delay after which the motor applied ``-(k x + c x')`` of the column's own state.

    Parameters
    ----------
    t_s, angle_rad, rate_radps, motor_torque_nm : (n,) array_like
        A device trace (`WheelDevice.trace`), one row per device period.
    stiffness_nm_per_rad, damping_nms_per_rad : float
        k (K_col) and c (lambda_col) of the force feedback.
    max_lag : int, optional
        Longest lag tried [device periods].

    Returns
    -------
    float
        The lag with the least squared torque error, times the median device period [s];
        nan for a trace of fewer than 2 periods.
    """
    t = np.asarray(t_s, dtype=float)
    law = -(stiffness_nm_per_rad * np.asarray(angle_rad, dtype=float)
            + damping_nms_per_rad * np.asarray(rate_radps, dtype=float))
    torque = np.asarray(motor_torque_nm, dtype=float)
    if t.size < 2:
        return math.nan
    errors = [float(np.mean((torque[lag:] - law[:law.size - lag]) ** 2))
              for lag in range(min(max_lag, t.size - 1))]
    return float(np.argmin(errors)) * float(np.median(np.diff(t)))
