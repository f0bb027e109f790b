# SPDX-License-Identifier: Apache-2.0
"""The simulator's vehicle loop for one trial, tick by tick, without ROS.

vehicle_dynamics wraps this: it feeds the latest steering and pedal inputs, calls `tick`
at the integration rate (500 Hz by default, section 2.1.2) and publishes what comes out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from driver_sim.core.free_speed import road_end_reached
from driver_sim.core.longitudinal_model import longitudinal_accel_mps2
from driver_sim.core.preview import lateral_axis_crossing, next_search_hint_m
from driver_sim.core.road import Road
from driver_sim.core.steering_column import column_torque_nm
from driver_sim.core.vehicle_dynamics import VehicleIntegrator, initial_state
from driver_sim.core.vehicle_model import VehicleParams
from driver_sim.errors import ConfigError

__all__ = ['Tick', 'TrialSetup', 'VehicleLoop']


@dataclass(frozen=True, slots=True)
class TrialSetup:
    """What the vehicle needs to know about a trial.

    Attributes
    ----------
    index : int
        Trial index.
    t0_s : float
        Time stamp of tick 0 [s].
    speed_mps : float
        Fixed speed; 0 lets the pedals set it (Appendix B).
    initial_speed_mps : float
        Start speed when the pedals are used.
    duration_s : float
        Trial length, rounded up to whole driver periods; 0 runs until stopped. A
        free-speed trial (``speed_mps`` 0) also ends at the end of its road: at the first
        driver instant whose lateral-axis crossing S_p0 (eq. 3.29) is within
        ``ROAD_END_MARGIN_M`` (1 m) of it (``road_end_reached``), the instant at which
        ``simulate_free_speed`` stops.
    """

    index: int
    t0_s: float
    speed_mps: float
    initial_speed_mps: float
    duration_s: float


@dataclass(frozen=True, slots=True)
class Tick:
    """One integration step's output.

    Attributes
    ----------
    tick : int
        Steps since the trial started (0 is the initial state).
    t_s : float
        Its time stamp [s].
    state : ndarray
        ``[x, y, yaw, v, omega, U]``.
    accel_mps2 : float
        dU/dt.
    steer_rad, throttle : float
        Inputs applied over the step that produced it.
    torque_nm : float
        Column torque demand (spring + damper, Table A.6.2).
    sample : bool
        A driver sample instant (every ``driver_period_s``).
    done : bool
        The trial's last tick.
    """

    tick: int
    t_s: float
    state: np.ndarray
    accel_mps2: float
    steer_rad: float
    throttle: float
    torque_nm: float
    sample: bool
    done: bool


class VehicleLoop:
    """Integrate a trial at a fixed step with the latest inputs held.

    Parameters
    ----------
    vehicle : VehicleParams
        Vehicle.
    step_s : float
        Integration period h [s] (0.002).
    driver_period_s : float
        Driver sample period T [s], a whole number of steps (0.05 = 25 steps).
    """

    def __init__(self, vehicle: VehicleParams, step_s: float, driver_period_s: float) -> None:
        ratio = driver_period_s / step_s
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ConfigError(f'driver_period_s ({driver_period_s}) must be a whole number of '
                              f'integration steps ({step_s} s); e.g. 0.05 at 500 Hz')
        self.vehicle, self.step_s = vehicle, float(step_s)
        self.steps_per_sample = int(round(ratio))
        self.trial: TrialSetup | None = None
        self.tick_index = 0
        self.steer_rad = self.steer_rate_radps = 0.0
        self.throttle = 0.0
        self._state = np.zeros(6)
        self._plant: VehicleIntegrator | None = None
        self._n_ticks = 0
        self._road: Road | None = None      # free speed: watched for its end
        self._s_hint_m = 0.0
        self._ended = False

    @property
    def running(self) -> bool:
        """A trial is in progress and not finished."""
        return self.trial is not None and not self._ended and not (
            self._n_ticks and self.tick_index >= self._n_ticks)

    def start(self, trial: TrialSetup, road: Road) -> Tick:
        """Place the vehicle at the road's start, aligned and laterally at rest."""
        fixed = trial.speed_mps if trial.speed_mps > 0.0 else None
        speed = trial.speed_mps if fixed else trial.initial_speed_mps
        self._plant = VehicleIntegrator(self.vehicle, self.step_s, speed_mps=fixed)
        x0, y0 = road.position_at(road.s_m[0])
        self._state = initial_state(speed_mps=speed, x_m=float(x0), y_m=float(y0),
                                    yaw_rad=float(road.heading_at(road.s_m[0])))
        self.trial, self.tick_index = trial, 0
        # a whole number of driver periods, so the last tick is a lock-step barrier
        n = self.steps_per_sample
        self._n_ticks = (int(np.ceil(trial.duration_s / (n * self.step_s) - 1e-9)) * n
                         if trial.duration_s else 0)
        self.steer_rad = self.steer_rate_radps = self.throttle = 0.0
        self._road = road if fixed is None else None
        self._s_hint_m, self._ended = float(road.s_m[0]), False
        return self._output(accel=0.0)

    def stop(self) -> None:
        """End the trial now."""
        self.trial = None

    def set_steer(self, angle_rad: float, rate_radps: float) -> None:
        """The steering-wheel angle to hold from the next step."""
        self.steer_rad, self.steer_rate_radps = float(angle_rad), float(rate_radps)

    def set_pedals(self, throttle_ratio: float, brake_ratio: float) -> None:
        """phi = throttle - brake, clipped to [-1, 1] (Appendix B)."""
        self.throttle = float(np.clip(throttle_ratio - brake_ratio, -1.0, 1.0))

    def tick(self) -> Tick:
        """Advance one step and return the new state."""
        if self.trial is None or self._plant is None:
            raise ConfigError('no trial is running; call start() first')
        accel = 0.0
        if self._plant.speed_mps is None:
            accel = longitudinal_accel_mps2(self._state[5], self.throttle, self.vehicle)
        self._state = self._plant.step(self._state, self.steer_rad, self.throttle)
        self.tick_index += 1
        return self._output(accel=accel)

    def _output(self, *, accel: float) -> Tick:
        assert self.trial is not None
        k = self.tick_index
        sample = k % self.steps_per_sample == 0
        if sample and self._road is not None:
            self._ended = self._ended or self._at_road_end()
        return Tick(tick=k, t_s=self.trial.t0_s + k * self.step_s, state=self._state.copy(),
                    accel_mps2=accel, steer_rad=self.steer_rad, throttle=self.throttle,
                    torque_nm=column_torque_nm(self.steer_rad, self.steer_rate_radps,
                                               self.vehicle),
                    sample=sample,
                    done=self._ended or (bool(self._n_ticks) and k >= self._n_ticks))

    def _at_road_end(self) -> bool:
        """Free speed, at a driver instant: has the vehicle reached the end of the road?"""
        assert self._road is not None
        x, y, yaw, u = (float(v) for v in self._state[[0, 1, 2, 5]])
        s = lateral_axis_crossing(self._road, x, y, yaw, s_hint_m=self._s_hint_m)
        self._s_hint_m = next_search_hint_m(s, u, self.steps_per_sample * self.step_s)
        return road_end_reached(self._road, s)
