# SPDX-License-Identifier: Apache-2.0
"""The virtual human: LQR preview controller, delay, noise and NMS arm (Odhams 2006 ch. 3-4).

One call of `LqrPreviewDriver.steer` is one sample at T (Figures 3.21-3.33, 4.19-4.29)::

    u(k)      = -(k_fb . x_fb(k) + k_p . y_p(k))             driver frame, eq. 3.16
    u_d(k)    = u(k - N_tau)                                 whole-step delay tau
    G_I-III   delta(k) = u_d(k) + eta(k)
    G_IV      register input u_d(k) + eta(k); delta(k) = delta_1(k), the oldest (eq. 3.22)
    G_V       delta(k) = N(q) u_d(k) + eta(k)                noise after the NMS
    G_VI-VIII delta(k) = N(q) (u_d(k) + eta(k))              noise at the NMS input

where x_fb are the model's feedback states (v, omega, the G_IV register, the NMS states
delta and delta_dot for G_VI-G_VIII) and N(q) is N(s) of eq. 3.24 discretised by ZOH,
exact at the samples for an input held over the step. The noise entry point is a
parameter (``noise_entry``); the defaults follow the noise-model orders the thesis calls
correct (README, "Where driver noise enters").

With ``nms_in_plant=True`` the NMS is left to the plant (eq. 3.37: the vehicle then sees
the continuous NMS output); the driver returns delta_nms to hold and reads the NMS
states from the plant.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from driver_sim.core.driver_model import DriverParams, get_driver_model
from driver_sim.core.lqr_preview import DriverGains, driver_gains
from driver_sim.core.nms import nms_lead_state_space
from driver_sim.core.noise import NoiseGenerator, NoiseParams
from driver_sim.core.param_meta import param
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams, discretize_zoh
from driver_sim.errors import ConfigError

__all__ = [
    'NOISE_ENTRIES',
    'DriverStep',
    'LqrPreviewDriver',
    'SteeringDriver',
    'VirtualDriverParams',
    'whole_steps',
]

FloatArray = npt.NDArray[np.float64]

NOISE_ENTRIES = ('steer', 'nms_input')


def whole_steps(duration_s: float, sample_period_s: float, name: str) -> int:
    """``duration_s / sample_period_s`` as an int, or ConfigError if it is not whole.

    Parameters
    ----------
    duration_s : float
        A duration [s], >= 0.
    sample_period_s : float
        T [s].
    name : str
        Name of the setting, for the error message.

    Returns
    -------
    int
        The number of whole sample periods.

    Raises
    ------
    ConfigError
        If `duration_s` is negative or not a whole number of periods.
    """
    ratio = duration_s / sample_period_s
    if not (np.isfinite(ratio) and ratio >= -1e-9 and abs(ratio - round(ratio)) < 1e-6):
        raise ConfigError(f'{name} ({duration_s!r} s) must be a whole number (>= 0) of '
                          f'sample periods ({sample_period_s!r} s)')
    return int(round(ratio))


@dataclass(frozen=True, slots=True)
class VirtualDriverParams:
    """A complete virtual driver: controller plus human limitations.

    Attributes
    ----------
    driver : DriverParams
        Model and LQR weights.
    loop_delay_s : float
        tau, whole steps of T between perception and action (section 3.4: 0 or 0.2 s).
        The default 0 is the one default of driver files and the virtual_driver node;
        the delays fitted in Table 5.3 depend on the model, so files state theirs.
    noise : NoiseParams
        Driver noise eta (section 4.1).
    noise_entry : str or None
        ``'steer'`` or ``'nms_input'``; None takes the model's default.
    max_steer_rad : float
        Saturation of the steering-wheel angle [rad] (1.5 turns).
    """

    driver: DriverParams = field(default_factory=DriverParams)
    loop_delay_s: float = param(0.0, unit='s', doc='tau, whole sample periods between '
                                'perception and action; 0: the ideal controller of chapter 3 '
                                '(Table 5.3 fits 0.2 s, 0.1 s for G_II)', range=(0.0, 60.0))
    noise: NoiseParams = field(default_factory=NoiseParams)
    noise_entry: str | None = param(None, unit='', doc="where the noise enters; unset: the "
                                    "model's", choices=NOISE_ENTRIES)
    max_steer_rad: float = param(3.0 * np.pi, unit='rad', doc='saturation of the '
                                 'steering-wheel angle (1.5 turns)', range=(0.001, 100.0))

    def __post_init__(self) -> None:
        whole_steps(self.loop_delay_s, self.driver.sample_period_s, 'loop_delay_s')
        if self.loop_delay_s >= self.driver.preview_time_s:
            raise ConfigError(f'loop_delay_s ({self.loop_delay_s}) must be shorter than the '
                              f'preview ({self.driver.preview_time_s} s)')
        if self.noise_entry is not None and self.noise_entry not in NOISE_ENTRIES:
            raise ConfigError(f'unknown noise_entry {self.noise_entry!r}; valid: '
                              f'{", ".join(NOISE_ENTRIES)}')
        if self.noise_entry == 'nms_input' and not self.driver.has_nms:
            raise ConfigError(f'noise_entry nms_input needs an NMS model (G_V-G_VIII), '
                              f'not {self.driver.model}')
        if not (np.isfinite(self.max_steer_rad) and self.max_steer_rad > 0.0):
            raise ConfigError(f'max_steer_rad must be > 0, got {self.max_steer_rad!r}')

    @property
    def loop_delay_steps(self) -> int:
        """N_tau."""
        return whole_steps(self.loop_delay_s, self.driver.sample_period_s, 'loop_delay_s')

    @property
    def resolved_noise_entry(self) -> str:
        """The noise entry actually used."""
        if self.noise_entry is not None:
            return self.noise_entry
        return get_driver_model(self.driver.model).default_noise_entry


@dataclass(frozen=True, slots=True)
class DriverStep:
    """What the driver did at one sample.

    Attributes
    ----------
    steer_wheel_angle_rad : float
        delta, the steering-wheel angle at this sample [rad] (what a human's wheel shows).
    held_input_rad : float
        What the plant holds over the next step: delta, or delta_nms when the plant
        simulates the NMS.
    steer_offset_rad : float
        Added after the plant's NMS (noise at 'steer' with ``nms_in_plant``), else 0.
    lqr_output_rad : float
        u(k), the controller output before the delay [rad].
    nms_input_rad : float
        delta_nms (NMS models), else equal to the delayed output [rad].
    noise_rad : float
        eta(k) [rad].
    saturated : bool
        True if the wheel angle was limited to ``max_steer_rad``.
    """

    steer_wheel_angle_rad: float
    held_input_rad: float
    steer_offset_rad: float
    lqr_output_rad: float
    nms_input_rad: float
    noise_rad: float
    saturated: bool


class SteeringDriver(ABC):
    """A driver sampled at T. `steer` checks the inputs and saturates the output."""

    max_steer_rad: float
    preview_points: int

    def steer(self, lateral_velocity_mps: float, yaw_rate_radps: float,
              preview_offsets_m: npt.ArrayLike, *,
              nms_state: npt.ArrayLike | None = None) -> DriverStep:
        """One driver sample.

        Parameters
        ----------
        lateral_velocity_mps, yaw_rate_radps : float
            Vehicle states v [m/s], omega [rad/s].
        preview_offsets_m : (n_p + 1,) array_like
            y_p0..y_pn from ``preview.preview_offsets`` [m].
        nms_state : (2,) array_like, optional
            Plant NMS states [delta, delta_dot], needed with ``nms_in_plant``.

        Returns
        -------
        DriverStep
            The (saturated) output and the internal terms.

        Raises
        ------
        ConfigError
            If an input is non-finite or the preview has the wrong length.
        """
        y_p = np.asarray(preview_offsets_m, dtype=float)
        if y_p.shape != (self.preview_points + 1,):
            raise ConfigError(f'preview_offsets_m must have {self.preview_points + 1} values, '
                              f'got shape {y_p.shape}')
        if not (np.isfinite(lateral_velocity_mps) and np.isfinite(yaw_rate_radps)
                and np.all(np.isfinite(y_p))):
            raise ConfigError('driver inputs must be finite, got v='
                              f'{lateral_velocity_mps!r}, omega={yaw_rate_radps!r} and '
                              f'{int(np.sum(~np.isfinite(y_p)))} non-finite preview offsets')
        nms = None if nms_state is None else np.asarray(nms_state, dtype=float)
        step = self._steer_unsaturated(float(lateral_velocity_mps), float(yaw_rate_radps),
                                       y_p, nms)
        lim = self.max_steer_rad
        if abs(step.steer_wheel_angle_rad) <= lim and abs(step.held_input_rad) <= lim:
            return step
        clip = float(np.clip(step.steer_wheel_angle_rad, -lim, lim))
        held = float(np.clip(step.held_input_rad, -lim, lim))
        return DriverStep(clip, held, step.steer_offset_rad, step.lqr_output_rad,
                          step.nms_input_rad, step.noise_rad, True)

    @abstractmethod
    def _steer_unsaturated(self, v: float, omega: float, y_p: FloatArray,
                           nms_state: FloatArray | None) -> DriverStep:
        """Model-specific part of `steer`."""


class LqrPreviewDriver(SteeringDriver):
    """Any of G_I...G_VIII driving at a fixed speed.

    Parameters
    ----------
    params : VirtualDriverParams
        Driver, delay, noise.
    speed_mps : float
        U [m/s] the controller is designed for.
    vehicle : VehicleParams, optional
        The vehicle the driver has learnt.
    rng : numpy.random.Generator, optional
        Noise source (required when the noise RMS is > 0 and `noise_source` is None).
    noise_source : callable, optional
        Returns the next eta sample; overrides `rng` (e.g. a precomputed sequence).
    nms_in_plant : bool, optional
        Leave the NMS to the plant (eq. 3.37) instead of simulating it here.
    gains : DriverGains, optional
        Precomputed gains (must match `params` and `speed_mps`).
    """

    def __init__(self, params: VirtualDriverParams, speed_mps: float,
                 vehicle: VehicleParams = DEFAULT_VEHICLE, *,
                 rng: np.random.Generator | None = None,
                 noise_source: Callable[[], float] | None = None, nms_in_plant: bool = False,
                 gains: DriverGains | None = None) -> None:
        self.params = params
        self.gains = gains if gains is not None else driver_gains(params.driver, speed_mps,
                                                                  vehicle)
        self.max_steer_rad = params.max_steer_rad
        self.preview_points = params.driver.preview_points
        self._noise_entry = params.resolved_noise_entry
        self._nms_in_plant = nms_in_plant and params.driver.has_nms
        if noise_source is not None:
            self._noise = noise_source
        elif params.noise.rms_rad > 0.0:
            if rng is None:
                raise ConfigError('a noisy driver needs rng (numpy.random.Generator) or '
                                  'noise_source')
            self._noise = NoiseGenerator(params.noise, params.driver.sample_period_s, rng).next
        else:
            self._noise = _zero
        self._fb_names = self.gains.feedback_names
        self._k_fb = self.gains.feedback_gains
        self._k_p = self.gains.preview_gains
        self._nd = int(params.driver.delay_states) if params.driver.model == 'G_IV' else 0
        if params.driver.has_nms:
            A, B, C, D = nms_lead_state_space(params.driver.nms)
            self._nms_ad, self._nms_bd = discretize_zoh(A, B, params.driver.sample_period_s)
            self._nms_c, self._nms_d = C[0], float(D[0, 0])
        self.reset()

    def retune(self, speed_mps: float, vehicle: VehicleParams = DEFAULT_VEHICLE, *,
               gains: DriverGains | None = None) -> None:
        """Design the gains for another speed, keeping the delay line and NMS state.

        Gain scheduling for free-speed trials: the preview keeps its number of points (its
        spacing follows the speed), so only the gains change.

        Parameters
        ----------
        speed_mps : float
            The new design speed U [m/s].
        vehicle : VehicleParams, optional
            The vehicle the driver has learnt.
        gains : DriverGains, optional
            Precomputed gains for `speed_mps` (e.g. from a cache).
        """
        self.gains = gains if gains is not None else driver_gains(self.params.driver,
                                                                  speed_mps, vehicle)
        self._k_fb = self.gains.feedback_gains
        self._k_p = self.gains.preview_gains

    def reset(self) -> None:
        """Forget the delay line, register and NMS state (start of a trial)."""
        self._delay: deque[float] = deque([0.0] * self.params.loop_delay_steps)
        self._register = np.zeros(self._nd)
        self._nms_x = np.zeros(2)

    @property
    def nms_state(self) -> FloatArray:
        """The driver's own NMS states [delta, delta_dot] (when it simulates the NMS)."""
        return self._nms_x.copy()

    def _feedback(self, v: float, omega: float, nms_x: FloatArray) -> FloatArray:
        values = {'v': v, 'omega': omega, 'delta': float(nms_x[0]),
                  'delta_dot': float(nms_x[1])}
        for i in range(self._nd):
            values[f'delta_{i + 1}'] = float(self._register[i])
        return np.array([values[n] for n in self._fb_names])

    def _steer_unsaturated(self, v: float, omega: float, y_p: FloatArray,
                           nms_state: FloatArray | None) -> DriverStep:
        if self._nms_in_plant:
            if nms_state is None or nms_state.shape != (2,):
                raise ConfigError('nms_in_plant needs nms_state=[delta, delta_dot] from '
                                  'the plant at every sample')
            nms_x = nms_state
        else:
            nms_x = self._nms_x
        u = -float(self._k_fb @ self._feedback(v, omega, nms_x) + self._k_p @ y_p)
        if self._delay:
            self._delay.append(u)
            u_d = self._delay.popleft()
        else:
            u_d = u
        eta = float(self._noise())
        at_steer = self._noise_entry == 'steer'
        if self._nd:
            out = float(self._register[0])
            self._register[:-1] = self._register[1:]
            self._register[-1] = u_d + eta
            return DriverStep(out, out, 0.0, u, u_d + eta, eta, False)
        if not self.params.driver.has_nms:
            out = u_d + eta
            return DriverStep(out, out, 0.0, u, out, eta, False)
        d_nms = u_d + (0.0 if at_steer else eta)
        wheel = float(self._nms_c @ nms_x + self._nms_d * d_nms) + (eta if at_steer else 0.0)
        if self._nms_in_plant:
            return DriverStep(wheel, d_nms, eta if at_steer else 0.0, u, d_nms, eta, False)
        self._nms_x = self._nms_ad @ self._nms_x + self._nms_bd[:, 0] * d_nms
        return DriverStep(wheel, wheel, 0.0, u, d_nms, eta, False)


def _zero() -> float:
    return 0.0
