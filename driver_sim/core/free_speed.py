# SPDX-License-Identifier: Apache-2.0
"""Closed-loop free-speed drive: the chapter-2 experiment (section 2.1.7) with a virtual driver.

As `closed_loop.simulate_closed_loop`, but the speed is the vehicle's own (eq. B.1 with the
pedals of `speed_control.FreeSpeedDriver`), the steering gains are scheduled on speed, and
the preview spacing is ``U_d T`` for the design speed U_d. Each sample k at ``t = k T`` is
one step of ``driver_step.DriverStepper`` (the preview of section 3.4.2 and the vehicle's
states give the steer, the position along the road the pedals), and the nonlinear vehicle
(RK4, `vehicle_dynamics`) is advanced over T with both held. The run ends at the end of
the road (as the graph's free-speed trials do) or after `max_duration_s`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from driver_sim.core.driver_step import DriverStepper
from driver_sim.core.lateral_error import exact_trajectory_errors
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.path_error_speed import PathErrorExperience
from driver_sim.core.road import Road
from driver_sim.core.speed_control import SpeedChoiceParams
from driver_sim.core.vehicle_dynamics import VehicleIntegrator, initial_state
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError

__all__ = ['ROAD_END_MARGIN_M', 'FreeSpeedResult', 'road_end_reached', 'simulate_free_speed']

#: A free-speed run ends at the first driver instant whose lateral-axis crossing S_p0
#: (eq. 3.29) is within this of the road's end (the graph's vehicle ends trials alike).
ROAD_END_MARGIN_M = 1.0

FloatArray = npt.NDArray[np.float64]


def road_end_reached(road: Road, s_p0_m: float) -> bool:
    """Does a free-speed run end at this instant (S_p0 within `ROAD_END_MARGIN_M` of the end)?

    The one test of both ``simulate_free_speed`` and the graph's ``sim.vehicle_loop``, so
    the two end their drives at the same instant.

    Parameters
    ----------
    road : Road
        The road driven.
    s_p0_m : float
        Where the road crosses the vehicle's lateral axis at this instant (eq. 3.29) [m].

    Returns
    -------
    bool
        True when the run ends here.
    """
    return s_p0_m >= float(road.s_m[-1]) - ROAD_END_MARGIN_M


@dataclass(frozen=True, slots=True)
class FreeSpeedResult:
    """Time series of a free-speed run, one row per driver sample.

    Attributes
    ----------
    time_s : (n,) ndarray
        t = k T [s].
    x_m, y_m, yaw_rad, lateral_velocity_mps, yaw_rate_radps, speed_mps : (n,) ndarray
        Vehicle state.
    steer_wheel_angle_rad : (n,) ndarray
        delta.
    steer_wheel_rate_radps : (n,) ndarray
        d delta / dt, the causal backward difference (as `SimulationResult`).
    lqr_output_rad, nms_input_rad, noise_rad : (n,) ndarray
        Controller output u, delayed output and noise eta (as `SimulationResult`).
    preview_offsets_m : (n, n_p + 1) ndarray
        y_p seen at each sample (spaced ``U_d T``).
    s_p0_m : (n,) ndarray
        S_p0, where the road crossed the vehicle's lateral axis (eq. 3.29) [m].
    saturated : (n,) ndarray of bool
        Samples where the wheel angle hit its limit.
    throttle_ratio, brake_ratio : (n,) ndarray
        Pedals, each in [0, 1].
    design_speed_mps : (n,) ndarray
        Speed the steering gains were designed for.
    target_speed_mps : (n,) ndarray
        The speed-choice target at the vehicle's position.
    s_m, lateral_error_m, heading_error_rad, lane_width_m : (n,) ndarray
        Exact perpendicular foot, e_y, heading error and W.
    sample_period_s : float
        T.
    chosen_curve_speeds_mps : (c,) ndarray
        Path-error speed choice: the speed chosen on approach to each curve (its
        constant-radius sections, in road order); empty for the regression model.
    """

    time_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    lateral_velocity_mps: FloatArray
    yaw_rate_radps: FloatArray
    speed_mps: FloatArray
    steer_wheel_angle_rad: FloatArray
    steer_wheel_rate_radps: FloatArray
    lqr_output_rad: FloatArray
    nms_input_rad: FloatArray
    noise_rad: FloatArray
    preview_offsets_m: FloatArray
    s_p0_m: FloatArray
    saturated: npt.NDArray[np.bool_]
    throttle_ratio: FloatArray
    brake_ratio: FloatArray
    design_speed_mps: FloatArray
    target_speed_mps: FloatArray
    s_m: FloatArray
    lateral_error_m: FloatArray
    heading_error_rad: FloatArray
    lane_width_m: FloatArray
    sample_period_s: float
    chosen_curve_speeds_mps: FloatArray = field(default_factory=lambda: np.zeros(0))


def simulate_free_speed(road: Road, params: VirtualDriverParams,
                        speed_choice: SpeedChoiceParams, *, rng: np.random.Generator,
                        initial_speed_mps: float = 20.0, max_duration_s: float = 3600.0,
                        vehicle: VehicleParams = DEFAULT_VEHICLE,
                        substeps: int = 5,
                        experience: PathErrorExperience | None = None) -> FreeSpeedResult:
    """Drive `road` from its start to its end choosing the speed.

    Parameters
    ----------
    road : Road
        The road, e.g. ``road_generators.chapter2_experiment``.
    params : VirtualDriverParams
        Steering driver. Models with an NMS are not supported here (their NMS would have to
        be re-tuned with the gains).
    speed_choice : SpeedChoiceParams
        Speed choice and pedal loop.
    rng : numpy.random.Generator
        Steering-noise source.
    initial_speed_mps : float, optional
        Speed at the start [m/s] (the session's ``initial_speed_mps``).
    max_duration_s : float, optional
        Stop after this long even if the road has not ended [s].
    vehicle : VehicleParams, optional
        The vehicle driven (and learnt by the driver).
    substeps : int, optional
        RK4 steps per driver sample (5: 100 Hz at T = 0.05 s).
    experience : PathErrorExperience, optional
        With ``speed_choice.model == 'path_error'``: the driver's experience so far (from
        earlier drives); it is updated in place curve by curve, so drives in a row learn.

    Returns
    -------
    FreeSpeedResult
        The drive.

    Raises
    ------
    ConfigError
        On bad numbers, an NMS model, or a divergent run.
    """
    if params.driver.has_nms:
        raise ConfigError(f'{params.driver.model} has an NMS; free-speed runs support the '
                          'models without one (G_I-G_IV)')
    if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
        raise ConfigError(f'substeps must be an integer >= 1, got {substeps!r}')
    for name, v in (('initial_speed_mps', initial_speed_mps),
                    ('max_duration_s', max_duration_s)):
        if not (np.isfinite(v) and v > 0.0):
            raise ConfigError(f'{name} must be > 0, got {v!r}')
    T = params.driver.sample_period_s
    s0 = float(road.s_m[0])
    driver = DriverStepper(params, road, vehicle=vehicle, speed_choice=speed_choice, rng=rng,
                           s_hint_m=s0, experience=experience)
    plant = VehicleIntegrator(vehicle, T / substeps)
    x0, y0 = road.position_at(s0)
    state = initial_state(speed_mps=initial_speed_mps, x_m=float(x0), y_m=float(y0),
                          yaw_rad=float(road.heading_at(s0)))
    n_max = int(np.ceil(max_duration_s / T))
    rows, cols, previews, sat = [], [], [], []
    for k in range(n_max):
        step = driver.step(k * T, state)
        if road_end_reached(road, step.s_p0_m):
            break
        assert step.pedals is not None and step.target_speed_mps is not None
        throttle, brake = step.pedals
        rows.append(state[:6].copy())
        cols.append((step.steer_wheel_angle_rad, throttle, brake, step.design_speed_mps,
                     step.target_speed_mps, step.lqr_output_rad, step.nms_input_rad,
                     step.noise_rad, step.steer_wheel_rate_radps, step.s_p0_m))
        previews.append(step.preview_offsets_m)
        sat.append(step.saturated)
        for _ in range(substeps):
            state = plant.step(state, step.held_input_rad, throttle - brake)
        if not np.all(np.isfinite(state)):
            raise ConfigError(f'the free-speed run diverged at t={k * T:.2f} s (non-finite '
                              'state); the closed loop is unstable')
    if not rows:
        raise ConfigError('the road ends before the first sample; use a longer road')
    r, c = np.array(rows), np.array(cols)
    err = exact_trajectory_errors(road, r[:, 0], r[:, 1], r[:, 2], s_start_m=s0)
    return FreeSpeedResult(
        time_s=np.asarray(T * np.arange(r.shape[0]), dtype=np.float64),
        x_m=r[:, 0], y_m=r[:, 1], yaw_rad=r[:, 2], lateral_velocity_mps=r[:, 3],
        yaw_rate_radps=r[:, 4], speed_mps=r[:, 5], steer_wheel_angle_rad=c[:, 0],
        steer_wheel_rate_radps=c[:, 8],
        lqr_output_rad=c[:, 5], nms_input_rad=c[:, 6], noise_rad=c[:, 7],
        preview_offsets_m=np.array(previews), s_p0_m=c[:, 9], saturated=np.array(sat, dtype=bool),
        throttle_ratio=c[:, 1], brake_ratio=c[:, 2], design_speed_mps=c[:, 3],
        target_speed_mps=c[:, 4], s_m=err.s_m, lateral_error_m=err.lateral_error_m,
        heading_error_rad=err.heading_error_rad, lane_width_m=err.lane_width_m,
        sample_period_s=T, chosen_curve_speeds_mps=_chosen_speeds(driver))


def _chosen_speeds(driver: DriverStepper) -> FloatArray:
    chooser = getattr(driver.driver, 'chooser', None)
    if chooser is None:
        return np.zeros(0)
    return np.array([c.speed_mps for c in chooser.choices], dtype=np.float64)
