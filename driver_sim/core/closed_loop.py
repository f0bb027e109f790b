# SPDX-License-Identifier: Apache-2.0
"""Closed-loop driver-vehicle simulation on a road, Odhams (2006) section 3.4.1, Fig. 4.19.

Each sample k at ``t = k T``: the driver's step (``driver_step.DriverStepper``: the
preview of section 3.4.2 from the vehicle's pose, then ``lqr_driver``) gives the
steering-wheel angle and its rate, and the vehicle (``vehicle_dynamics``, exact ZOH +
eq. 3.27) is advanced over T with that angle held, in ``substeps`` equal steps. NMS models
either run their NMS inside the driver and hand the vehicle held samples
(``nms_coupling='held'``, what the ROS graph does) or leave it to the plant so the vehicle
sees the continuous NMS output (``'continuous'``, eq. 3.37, the thesis's simulation).
Lateral and heading errors are the exact perpendicular ones (Appendix C generalised).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from driver_sim.core.conventions import DEG_PER_RAD
from driver_sim.core.driver_step import DriverStepper
from driver_sim.core.lateral_error import exact_trajectory_errors, lane_departure
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.nms import nms_lead_state_space
from driver_sim.core.noise import driver_noise
from driver_sim.core.road import Road
from driver_sim.core.trial_summary import counted_samples, hold_times_s, rms, trial_figures
from driver_sim.core.vehicle_dynamics import VehicleIntegrator, initial_state
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError

if TYPE_CHECKING:
    from driver_sim.core.free_speed import FreeSpeedResult

__all__ = ['NMS_COUPLINGS', 'SimulationResult', 'simulate_closed_loop', 'summarize']

FloatArray = npt.NDArray[np.float64]

NMS_COUPLINGS = ('continuous', 'held')


@dataclass(frozen=True, slots=True)
class SimulationResult:
    """Time series of a closed-loop run, one row per driver sample.

    Attributes
    ----------
    time_s : (n,) ndarray
        t = k T [s].
    x_m, y_m, yaw_rad : (n,) ndarray
        Vehicle pose [m, m, rad].
    lateral_velocity_mps, yaw_rate_radps : (n,) ndarray
        v, omega.
    speed_mps : float
        U.
    steer_wheel_angle_rad : (n,) ndarray
        delta (delta_out for NMS models) at each sample.
    steer_wheel_rate_radps : (n,) ndarray
        d delta / dt, the causal backward difference of ``driver_step.steer_rate_radps``
        (delta(-1) = 0), as the virtual driver node publishes it.
    lqr_output_rad, nms_input_rad, noise_rad : (n,) ndarray
        Controller output u, NMS input delta_nms and noise eta.
    preview_offsets_m : (n, n_p + 1) ndarray
        y_p seen at each sample.
    s_p0_m : (n,) ndarray
        S_p0, where the road crossed the vehicle's lateral axis (eq. 3.29) [m].
    s_m, lateral_error_m, heading_error_rad : (n,) ndarray
        Exact perpendicular foot, e_y and heading error.
    lane_width_m : (n,) ndarray
        W at the foot.
    sample_period_s : float
        T.
    saturated : (n,) ndarray of bool
        Samples where the wheel angle hit its limit.
    """

    time_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    lateral_velocity_mps: FloatArray
    yaw_rate_radps: FloatArray
    speed_mps: float
    steer_wheel_angle_rad: FloatArray
    steer_wheel_rate_radps: FloatArray
    lqr_output_rad: FloatArray
    nms_input_rad: FloatArray
    noise_rad: FloatArray
    preview_offsets_m: FloatArray
    s_p0_m: FloatArray
    s_m: FloatArray
    lateral_error_m: FloatArray
    heading_error_rad: FloatArray
    lane_width_m: FloatArray
    sample_period_s: float
    saturated: npt.NDArray[np.bool_]


def simulate_closed_loop(road: Road, params: VirtualDriverParams, *, speed_mps: float,
                         duration_s: float, rng: np.random.Generator,
                         vehicle: VehicleParams = DEFAULT_VEHICLE,
                         nms_coupling: str = 'continuous', noise_scale: str = 'sample',
                         substeps: int = 1, start_s_m: float = 0.0,
                         noise_rad: npt.ArrayLike | None = None) -> SimulationResult:
    """Drive `road` at `speed_mps` with a virtual driver.

    Parameters
    ----------
    road : Road
        The road; it must extend ``U (duration + T_p)`` beyond `start_s_m`.
    params : VirtualDriverParams
        Driver model, weights, delay and noise.
    speed_mps : float
        Fixed forward speed U [m/s].
    duration_s : float
        Length of the run [s].
    rng : numpy.random.Generator
        Noise source (consumed even when the noise is zero, so runs stay comparable).
    vehicle : VehicleParams, optional
        The vehicle driven (and learnt by the driver).
    nms_coupling : {'continuous', 'held'}, optional
        See the module docstring.
    noise_scale : {'sample', 'expected'}, optional
        ``'sample'``: eta has exactly the requested RMS over the run (the thesis);
        ``'expected'``: as an online driver draws it sample by sample.
    substeps : int, optional
        Vehicle integration steps per driver sample (25 mirrors the 500 Hz simulator).
    start_s_m : float, optional
        Where on the road the run starts, on the spine, aligned with it.
    noise_rad : (n,) array_like, optional
        The noise sequence eta itself, one value per driver sample (``round(duration_s /
        T)``), instead of drawing it from ``params.noise`` (e.g. an identified H' driven
        by white noise of the identified Xi(eps): ``offline.rerun``); `rng` is not used.

    Returns
    -------
    SimulationResult
        Everything an identification needs.

    Raises
    ------
    ConfigError
        On a road too short, an unknown coupling, or bad numbers.
    """
    if nms_coupling not in NMS_COUPLINGS:
        raise ConfigError(f'unknown nms_coupling {nms_coupling!r}; valid: '
                          f'{", ".join(NMS_COUPLINGS)}')
    if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
        raise ConfigError(f'substeps must be an integer >= 1, got {substeps!r}')
    if not (np.isfinite(duration_s) and duration_s > 0.0):
        raise ConfigError(f'duration_s must be > 0, got {duration_s!r}')
    if not (np.isfinite(speed_mps) and speed_mps > 0.0):
        raise ConfigError(f'speed_mps must be > 0, got {speed_mps!r}; the driver models are '
                          'built for forward driving at a fixed speed')
    dp = params.driver
    T, n_p = dp.sample_period_s, dp.preview_points
    n = int(round(duration_s / T))
    need = start_s_m + speed_mps * (duration_s + dp.preview_time_s)
    if road.s_m[-1] < need:
        raise ConfigError(f'the road ends at S={road.s_m[-1]:.0f} m but a {duration_s} s '
                          f'run at {speed_mps} m/s with {dp.preview_time_s} s preview needs '
                          f'{need:.0f} m; use a longer road or a shorter duration_s')
    in_plant = dp.has_nms and nms_coupling == 'continuous'
    if noise_rad is None:
        noise = driver_noise(n, params.noise, T, rng, scale=noise_scale)
    else:
        noise = np.asarray(noise_rad, dtype=float)
        if noise.shape != (n,) or not np.all(np.isfinite(noise)):
            raise ConfigError(f'noise_rad must hold {n} finite values (one per driver '
                              f'sample of the {duration_s} s run), got shape {noise.shape}')
    it = iter(noise)
    driver = DriverStepper(params, road, vehicle=vehicle, speed_mps=speed_mps,
                           noise_source=lambda: next(it), nms_in_plant=in_plant,
                           s_hint_m=start_s_m)
    nms_filter = None
    if in_plant:
        A, B, C, D = nms_lead_state_space(dp.nms)
        nms_filter = (A, B, C, D)
    plant = VehicleIntegrator(vehicle, T / substeps, speed_mps=speed_mps,
                              steer_filter=nms_filter)
    x0, y0 = road.position_at(start_s_m)
    state = initial_state(speed_mps=speed_mps, x_m=float(x0), y_m=float(y0),
                          yaw_rad=float(road.heading_at(start_s_m)),
                          filter_states=plant.filter_states)
    rows = np.empty((n, 6))
    cols = np.empty((n, 5))
    sat = np.zeros(n, dtype=bool)
    previews = np.empty((n, n_p + 1))
    s_p0 = np.empty(n)
    for k in range(n):
        step = driver.step(k * T, state, nms_state=state[6:8] if in_plant else None)
        rows[k] = state[:6]
        cols[k] = (step.steer_wheel_angle_rad, step.steer_wheel_rate_radps,
                   step.lqr_output_rad, step.nms_input_rad, step.noise_rad)
        sat[k] = step.saturated
        previews[k] = step.preview_offsets_m
        s_p0[k] = step.s_p0_m
        for _ in range(substeps):
            state = plant.step(state, step.held_input_rad, steer_offset=step.steer_offset_rad)
        if not np.all(np.isfinite(state)):
            raise ConfigError(f'the simulation diverged at t={k * T:.2f} s (non-finite '
                              'state); the closed loop is unstable')
    err = exact_trajectory_errors(road, rows[:, 0], rows[:, 1], rows[:, 2], s_start_m=start_s_m)
    return SimulationResult(
        time_s=np.asarray(T * np.arange(n), dtype=np.float64),
        x_m=rows[:, 0], y_m=rows[:, 1], yaw_rad=rows[:, 2],
        lateral_velocity_mps=rows[:, 3], yaw_rate_radps=rows[:, 4], speed_mps=float(speed_mps),
        steer_wheel_angle_rad=cols[:, 0], steer_wheel_rate_radps=cols[:, 1],
        lqr_output_rad=cols[:, 2], nms_input_rad=cols[:, 3], noise_rad=cols[:, 4],
        preview_offsets_m=previews, s_p0_m=s_p0, s_m=err.s_m, lateral_error_m=err.lateral_error_m,
        heading_error_rad=err.heading_error_rad, lane_width_m=err.lane_width_m,
        sample_period_s=T, saturated=sat)


def summarize(result: SimulationResult | FreeSpeedResult, *, vehicle_width_m: float = 2.0,
              skip_s: float = 0.0) -> dict[str, float]:
    """Unit-named summary figures of a run (degrees only here, for reporting).

    The rule of ``core.trial_summary``: the samples at least `skip_s` after the first count;
    each holds until the next (the last for no time), so ``duration_s`` is the time they
    cover and ``buzzer_time_s`` the time of those out of lane.

    Parameters
    ----------
    result : SimulationResult or FreeSpeedResult
        The run (fixed or free speed).
    vehicle_width_m : float, optional
        W_v for the lane-departure (buzzer) time [m].
    skip_s : float, optional
        Leave out the first `skip_s` seconds (the warm-up of section 5.1.2).

    Returns
    -------
    dict
        ``rms_steer_deg``, ``p95_steer_deg``, ``rms_lateral_error_m``,
        ``p95_lateral_error_m`` (of |e_y|), ``p95_heading_error_deg``,
        ``buzzer_time_s``, ``rms_noise_deg``, ``duration_s``, ``distance_m`` (speed held
        like the samples).

    Raises
    ------
    ConfigError
        If `skip_s` leaves no sample.
    """
    keep = counted_samples(result.time_s, float(result.time_s[0]), skip_s)
    t = result.time_s[keep]
    e = result.lateral_error_m[keep]
    out = lane_departure(e, result.lane_width_m[keep], vehicle_width_m)
    fig = trial_figures(t, result.steer_wheel_angle_rad[keep], e,
                        result.heading_error_rad[keep], out)
    speed = np.broadcast_to(result.speed_mps, keep.shape)[keep]
    return {
        'rms_steer_deg': fig['rms_steer_deg'],
        'p95_steer_deg': fig['p95_steer_deg'],
        'rms_lateral_error_m': rms(e),
        'p95_lateral_error_m': fig['p95_lateral_error_m'],
        'p95_heading_error_deg': fig['p95_heading_error_deg'],
        'buzzer_time_s': fig['buzzer_time_s'],
        'rms_noise_deg': rms(result.noise_rad[keep]) * DEG_PER_RAD,
        'duration_s': fig['duration_s'],
        'distance_m': float(np.sum(speed * hold_times_s(t))),
    }
