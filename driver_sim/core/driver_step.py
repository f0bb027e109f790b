# SPDX-License-Identifier: Apache-2.0
"""One driver instant of the virtual driver: preview, steer, pedals, steer rate (Fig. 4.19).

At each driver instant ``t = k T`` `DriverStepper.step` takes the vehicle's state and

1. (free speed) schedules the steering gains on the speed U (`speed_control`) and takes
   the design speed U_d; at a fixed speed U_d is the trial's speed;
2. previews the road (section 3.4.2, eqs. 3.28-3.33) with points ``U_d T`` apart, the
   lateral-axis search starting from ``S_p0(k-1) + U(k-1) T``, where the previous
   crossing has moved to (the search hint);
3. steers (``lqr_driver``: eq. 3.16, the delay tau, the noise eta, the NMS arm);
4. (free speed) works the pedals for U at S_p0 (`speed_control.pedal_command`);
5. gives the steer rate by the causal backward difference `steer_rate_radps`
   ``(delta(k) - delta(k-1)) / T`` with ``delta(-1) = 0`` (the wheel is centred before the
   first instant): what an online driver can compute at k, and what the graph publishes.

It is the one step of ``closed_loop.simulate_closed_loop``, ``free_speed.simulate_free_speed``
and the virtual driver node, so the three drive alike by construction.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from driver_sim.core.lqr_driver import LqrPreviewDriver, VirtualDriverParams
from driver_sim.core.path_error_speed import PathErrorExperience
from driver_sim.core.preview import next_search_hint_m, preview_offsets
from driver_sim.core.road import Road
from driver_sim.core.speed_control import FreeSpeedDriver, SpeedChoiceParams
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError

__all__ = ['DriverSample', 'DriverStepper', 'steer_rate_radps']

FloatArray = npt.NDArray[np.float64]


def steer_rate_radps(steer_wheel_angle_rad: npt.ArrayLike, sample_period_s: float, *,
                     initial_rad: float = 0.0) -> FloatArray:
    """d delta / dt of the driver's samples by the causal backward difference.

    ``(delta(k) - delta(k-1)) / T``, with ``delta(-1) = initial_rad``: the rate
    `DriverStepper` gives at each instant (the same floating-point operations).

    Parameters
    ----------
    steer_wheel_angle_rad : (n,) array_like
        delta at the driver instants [rad].
    sample_period_s : float
        T [s].
    initial_rad : float, optional
        The wheel angle before the first sample [rad] (centred: 0).

    Returns
    -------
    (n,) ndarray
        The rate [rad/s].

    Raises
    ------
    ConfigError
        If `sample_period_s` is not > 0.
    """
    if not (np.isfinite(sample_period_s) and sample_period_s > 0.0):
        raise ConfigError(f'sample_period_s must be > 0, got {sample_period_s!r}')
    delta = np.asarray(steer_wheel_angle_rad, dtype=np.float64)
    return np.diff(delta, prepend=float(initial_rad)) / float(sample_period_s)


@dataclass(frozen=True, slots=True)
class DriverSample:
    """What the driver did at one instant.

    Attributes
    ----------
    time_s : float
        t, the instant of the state answered [s].
    steer_wheel_angle_rad : float
        delta, the (saturated) steering-wheel angle [rad].
    steer_wheel_rate_radps : float
        d delta / dt by the backward difference (`steer_rate_radps`) [rad/s].
    held_input_rad, steer_offset_rad : float
        What the plant holds over the next step and adds after its NMS
        (``lqr_driver.DriverStep``) [rad].
    lqr_output_rad, nms_input_rad, noise_rad : float
        u(k) before the delay, delta_nms (or the delayed output), eta(k) [rad].
    saturated : bool
        True if the wheel angle was limited to ``max_steer_rad``.
    preview_offsets_m : (n_p + 1,) ndarray
        y_p0..y_pn used [m].
    s_p0_m : float
        S_p0, where the road crosses the vehicle's lateral axis (eq. 3.29) [m].
    design_speed_mps : float
        U_d, the speed the gains are designed for [m/s].
    preview_spacing_m : float
        ``U_d T``, the spacing of the preview points [m].
    pedals : tuple of float or None
        ``(throttle_ratio, brake_ratio)`` in a free-speed drive, None at a fixed speed.
    target_speed_mps : float or None
        The speed-choice target at S_p0 (free speed), None at a fixed speed [m/s].
    """

    time_s: float
    steer_wheel_angle_rad: float
    steer_wheel_rate_radps: float
    held_input_rad: float
    steer_offset_rad: float
    lqr_output_rad: float
    nms_input_rad: float
    noise_rad: float
    saturated: bool
    preview_offsets_m: FloatArray
    s_p0_m: float
    design_speed_mps: float
    preview_spacing_m: float
    pedals: tuple[float, float] | None
    target_speed_mps: float | None


class DriverStepper:
    """The virtual driver on one road, stepped once per driver instant.

    It owns what carries over between instants: the preview search hint, the delay line,
    register and NMS state (in the wrapped ``LqrPreviewDriver``), the noise stream, the
    speed schedule (``FreeSpeedDriver``) and the previous wheel angle of the rate.

    Parameters
    ----------
    params : VirtualDriverParams
        Driver model, weights, delay and noise.
    road : Road
        The road driven (previewed as a subject sees it).
    vehicle : VehicleParams, optional
        The vehicle the driver has learnt.
    speed_mps : float, optional
        Fixed-speed drive: U the gains are designed for (and the preview spacing
        ``U T``) [m/s]. Give exactly one of `speed_mps` and `speed_choice`.
    speed_choice : SpeedChoiceParams, optional
        Free-speed drive: the driver chooses its speed, works the pedals and schedules its
        gains (all speed bands are designed here, at construction).
    rng : numpy.random.Generator, optional
        Noise source (needed when the noise RMS is > 0 and `noise_source` is None).
    noise_source : callable, optional
        Returns the next eta sample (e.g. a precomputed sequence); overrides `rng`.
    nms_in_plant : bool, optional
        Leave the NMS to the plant (eq. 3.37); `step` then needs its `nms_state`.
    s_hint_m : float, optional
        Where to look for S_p0 at the first instant [m]; None searches the whole road.
    experience : PathErrorExperience, optional
        A path-error speed choice's experience from earlier drives (learnt in place).

    Raises
    ------
    ConfigError
        On both or neither of `speed_mps` and `speed_choice`, a bad speed, or a driver
        the wrapped drivers refuse.
    """

    def __init__(self, params: VirtualDriverParams, road: Road, *,
                 vehicle: VehicleParams = DEFAULT_VEHICLE, speed_mps: float | None = None,
                 speed_choice: SpeedChoiceParams | None = None,
                 rng: np.random.Generator | None = None,
                 noise_source: Callable[[], float] | None = None, nms_in_plant: bool = False,
                 s_hint_m: float | None = None,
                 experience: PathErrorExperience | None = None) -> None:
        if (speed_mps is None) == (speed_choice is None):
            raise ConfigError('DriverStepper needs exactly one of speed_mps (a fixed-speed '
                              f'drive) and speed_choice (a free-speed drive), got speed_mps='
                              f'{speed_mps!r} and speed_choice={speed_choice!r}')
        self.params, self.road = params, road
        self.sample_period_s = params.driver.sample_period_s
        self._n_p = params.driver.preview_points
        self._s_hint = None if s_hint_m is None else float(s_hint_m)
        self._last_steer = 0.0
        self.driver: LqrPreviewDriver | FreeSpeedDriver
        if speed_choice is not None:
            self.driver = FreeSpeedDriver(params, speed_choice, road, vehicle, rng=rng,
                                          noise_source=noise_source, experience=experience)
            self._fixed_speed = 0.0
        else:
            assert speed_mps is not None
            if not (np.isfinite(speed_mps) and speed_mps > 0.0):
                raise ConfigError(f'speed_mps must be > 0, got {speed_mps!r}; the fixed-speed '
                                  'driver is designed for forward driving')
            self.driver = LqrPreviewDriver(params, speed_mps, vehicle, rng=rng,
                                           noise_source=noise_source,
                                           nms_in_plant=nms_in_plant)
            self._fixed_speed = float(speed_mps)

    @property
    def free_speed(self) -> bool:
        """True when the driver chooses its speed and works the pedals."""
        return isinstance(self.driver, FreeSpeedDriver)

    @property
    def s_hint_m(self) -> float | None:
        """Where the next instant's search for S_p0 starts [m] (None: the whole road)."""
        return self._s_hint

    def step(self, time_s: float, state: npt.ArrayLike, *,
             nms_state: npt.ArrayLike | None = None) -> DriverSample:
        """Answer the vehicle's state at one driver instant.

        Parameters
        ----------
        time_s : float
            t of the state [s], recorded in the sample. The driver is a sampled model:
            each call is the next instant, T after the previous one (the rate divides by
            T, not by a time difference, as a driver clocked at T does).
        state : (6,) array_like
            ``[x_m, y_m, yaw_rad, lateral_velocity_mps, yaw_rate_radps, speed_mps]``
            (``conventions.SIM_STATE_FIELDS``); extra trailing values are ignored.
        nms_state : (2,) array_like, optional
            The plant's NMS states [delta, delta_dot], needed with ``nms_in_plant``.

        Returns
        -------
        DriverSample
            Steer, rate, pedals and internals.

        Raises
        ------
        ConfigError
            On a state of the wrong shape or a non-finite time (non-finite states are
            refused by the steering driver).
        """
        x = np.asarray(state, dtype=np.float64)
        if x.ndim != 1 or x.size < 6:
            raise ConfigError(f'state must be [x_m, y_m, yaw_rad, lateral_velocity_mps, '
                              f'yaw_rate_radps, speed_mps], got shape {x.shape}')
        t = float(time_s)
        if not np.isfinite(t):
            raise ConfigError(f'time_s must be finite, got {time_s!r}')
        u = float(x[5])
        T = self.sample_period_s
        drv = self.driver
        if isinstance(drv, FreeSpeedDriver):   # the lane where the search starts (sec. 5.5)
            width = (None if not drv.speed_choice.width_schedule else float(
                self.road.width_at(self._s_hint if self._s_hint is not None
                                   else float(self.road.s_m[0]))))
            u_d = drv.schedule(u, width)
        else:
            u_d = self._fixed_speed
        pv = preview_offsets(self.road, float(x[0]), float(x[1]), float(x[2]), speed_mps=u_d,
                             sample_period_s=T, preview_points=self._n_p,
                             s_hint_m=self._s_hint)
        if isinstance(drv, FreeSpeedDriver):
            drv.observe(pv.s_p0_m, float(pv.offsets_m[0]), u)   # path-error speed choice
            step = drv.steer(float(x[3]), float(x[4]), pv.offsets_m)
            pedals: tuple[float, float] | None = drv.pedals(u, pv.s_p0_m)
            target: float | None = drv.profile.target_at(pv.s_p0_m)
        else:
            step = drv.steer(float(x[3]), float(x[4]), pv.offsets_m, nms_state=nms_state)
            pedals = target = None
        self._s_hint = next_search_hint_m(pv.s_p0_m, u, T)
        rate = (step.steer_wheel_angle_rad - self._last_steer) / T
        self._last_steer = step.steer_wheel_angle_rad
        return DriverSample(
            time_s=t, steer_wheel_angle_rad=step.steer_wheel_angle_rad,
            steer_wheel_rate_radps=rate, held_input_rad=step.held_input_rad,
            steer_offset_rad=step.steer_offset_rad, lqr_output_rad=step.lqr_output_rad,
            nms_input_rad=step.nms_input_rad, noise_rad=step.noise_rad,
            saturated=step.saturated, preview_offsets_m=pv.offsets_m, s_p0_m=pv.s_p0_m,
            design_speed_mps=u_d, preview_spacing_m=u_d * T, pedals=pedals,
            target_speed_mps=target)
