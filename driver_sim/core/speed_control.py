# SPDX-License-Identifier: Apache-2.0
"""A virtual driver's speed choice and pedal control for free-speed trials (chapter 2).

The thesis identifies how subjects chose their speed (section 2.2) but models no virtual
speed controller; this one exists so that a free-speed session (the 25-curve experiment of
section 2.1.7) can be run and checked without a human, like the LQR steering driver:

1. **Allowed speed** along the road from the speed-choice surface of eq. 2.3 at the local
   curvature and width, ``U_a(S) = min(U_max, a4 + b4 C + c4 W + d4 W C)`` with
   ``C = |curvature(S)|`` (Table 2.1 by default): on a straight eq. 2.3 gives
   ``a4 + c4 W``, in a constant-radius part the curve speed ``U_cc`` the subject chose.
2. **Target profile**: the allowed speed brought forward with a planned deceleration
   ``a_b``, ``U_t(S) = min over S' >= S of sqrt(U_a(S')^2 + 2 a_b (S' - S))``, so the
   driver brakes before a curve rather than in it.
3. **Pedals**: the acceleration that closes the gap to the target ``t_look`` ahead in
   ``tau``, ``a_d = (U_t(S + U t_look) - U) / tau``, through the inverse of eq. B.1
   (the driver has learnt the vehicle, as the LQR driver has): ``phi = (M a_d + A C_d U^2 +
   F_roll) U / P_max`` clipped to [-1, 1]; throttle = max(phi, 0), brake = max(-phi, 0).

The LQR steering gains are designed per speed band (`design_speed_mps`), so the steering
driver stays matched to the speed the pedals produce. A fixed pair of weights does not suit
every speed: the typical driver of Table 5.4 ({0.140, 19.4} at 20 m/s, G_I, 0.2 s delay)
loses stability above about 48 m/s, and the subjects themselves lowered their weights with
speed (Table 5.4: {0.0809, 16.8} at 40 m/s; Figures 5.22-5.26). `weight_schedule` therefore
gives {q_y, q_theta} at some speeds and they are interpolated log-linearly in speed
(extrapolated beyond the ends, which with `TABLE_5_4_TYPICAL` keeps the loop stable to
60 m/s on the vehicle of Table A.6.2).

Even so a driver with a 0.2 s delay cannot stabilise every vehicle at every speed (on the
neutral-steer vehicle of Table A.6.1 the scheduled typical driver loses stability above
about 43 m/s). `FreeSpeedDriver` therefore caps its target speed at the highest speed band
whose closed loop (section 3.4, `stability.closed_loop_stability`, linearised on a straight)
has a spectral radius below ``1 - stability_margin``, and reports it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from driver_sim.core.longitudinal_model import STANDSTILL_SPEED_MPS
from driver_sim.core.lqr_driver import DriverStep, LqrPreviewDriver, VirtualDriverParams
from driver_sim.core.lqr_preview import DriverGains, driver_gains
from driver_sim.core.param_meta import ParamMeta, param
from driver_sim.core.path_error_speed import (
    PathErrorChoiceParams,
    PathErrorExperience,
    PathErrorSpeedChooser,
)
from driver_sim.core.road import Road
from driver_sim.core.speed_models import TABLE_2_1, surface_speed_mps
from driver_sim.core.stability import closed_loop_stability
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError, DriverSimWarning

__all__ = ['COEFFICIENT_META', 'SPEED_CHOICE_MODELS', 'WEIGHT_SCHEDULE_META', 'FreeSpeedDriver',
           'SpeedChoiceParams', 'WIDTH_SCHEDULE_META',
           'SpeedProfile', 'TABLE_5_4_TYPICAL', 'design_speed_mps', 'pedal_command',
           'scheduled_weights']

FloatArray = npt.NDArray[np.float64]

#: How the curve speeds are chosen: the eq. 2.3 surface, or predicted path error.
SPEED_CHOICE_MODELS = ('regression', 'path_error')

#: Table 5.4, subjects 2-5 (typical, G_I, 2.5 m road): (speed [m/s], q_y, q_theta).
TABLE_5_4_TYPICAL = ((20.0, 0.140, 19.4), (40.0, 0.0809, 16.8))

#: `SpeedChoiceParams.coefficients`, entry by entry (defaults: TABLE_2_1).
COEFFICIENT_META = {
    'a4_mps': ParamMeta('m/s', 'a4 of eq. 2.3 (Table 2.1)', (-1e6, 1e6)),
    'b4_m2ps': ParamMeta('m^2/s', 'b4 of eq. 2.3 (Table 2.1)', (-1e6, 1e6)),
    'c4_1ps': ParamMeta('1/s', 'c4 of eq. 2.3 (Table 2.1)', (-1e6, 1e6)),
    'd4_mps': ParamMeta('m/s', 'd4 of eq. 2.3 (Table 2.1)', (-1e6, 1e6)),
}
#: `SpeedChoiceParams.weight_schedule`, column by column (rows: speed_mps, q_y, q_theta).
WEIGHT_SCHEDULE_META = {
    'weight_speeds_mps': ParamMeta('m/s', 'steering-weight schedule: speeds'),
    'weight_q_y': ParamMeta('1/m^2', 'steering-weight schedule: q_y at those speeds'),
    'weight_q_theta': ParamMeta('1/rad^2', 'steering-weight schedule: q_theta at those speeds'),
}
#: `SpeedChoiceParams.width_schedule`, column by column (rows: width_m, factors).
WIDTH_SCHEDULE_META = {
    'weight_widths_m': ParamMeta('m', 'section 5.5 width schedule: lane widths'),
    'weight_width_q_y_factor': ParamMeta('-', 'width schedule: q_y multiplied by this'),
    'weight_width_q_theta_factor': ParamMeta('-', 'width schedule: q_theta multiplied by '
                                             'this'),
}


@dataclass(frozen=True, slots=True)
class SpeedChoiceParams:
    """How a virtual driver chooses its speed.

    Attributes
    ----------
    coefficients : dict
        ``a4_mps, b4_m2ps, c4_1ps, d4_mps`` of eq. 2.3 (Table 2.1).
    max_speed_mps : float
        U_max, the cap on straights (the vehicle's top speed is about 63 m/s, App. B).
    decel_mps2 : float
        a_b, the planned braking before curves.
    lookahead_s : float
        t_look: the target is read this far ahead of the vehicle.
    time_constant_s : float
        tau of the speed loop.
    gain_speed_step_mps : float
        Width of the speed bands the steering gains are designed for.
    weight_schedule : tuple of (speed_mps, q_y, q_theta)
        Steering weights by speed, interpolated log-linearly (see the module docstring);
        empty keeps the driver's own weights at every speed.
    stability_margin : float
        The speed is capped where the steering loop's spectral radius reaches
        ``1 - stability_margin``.
    width_schedule : tuple of (width_m, q_y_factor, q_theta_factor)
        Section 5.5: "both q_y and q_theta change with width", so driver effort may vary
        with the lane instead of through lambda (Figure 2.27). The weights at speed U on a
        lane of width W are those of `weight_schedule` (or the driver's) times the factors,
        log-linear in W through the rows; empty: no change with width.
    model : str
        ``'regression'`` (eq. 2.3) or ``'path_error'`` (`core.path_error_speed`).
    path_error : PathErrorChoiceParams
        The path-error driver's strategy, weights, prior and forgetting.
    """

    coefficients: dict[str, float] = field(default_factory=lambda: dict(TABLE_2_1))
    max_speed_mps: float = param(60.0, unit='m/s', doc='U_max, cap on straights',
                                 range=(0.1, 200.0))
    decel_mps2: float = param(3.0, unit='m/s^2', doc='a_b, planned braking',
                              range=(0.001, 100.0))
    lookahead_s: float = param(1.0, unit='s', doc='t_look, the target is read this far ahead',
                               range=(0.0, 60.0))
    time_constant_s: float = param(1.0, unit='s', doc='tau of the speed loop',
                                   range=(0.001, 600.0))
    gain_speed_step_mps: float = param(1.0, unit='m/s', doc='steering gains designed per band '
                                       'of this width', range=(0.001, 100.0))
    weight_schedule: tuple[tuple[float, float, float], ...] = ()
    stability_margin: float = 0.01
    width_schedule: tuple[tuple[float, float, float], ...] = ()
    model: str = param('regression', unit='', doc='curve speeds from the eq. 2.3 surface '
                       '(regression) or from predicted path error (path_error, section 2.3)',
                       choices=SPEED_CHOICE_MODELS)
    path_error: PathErrorChoiceParams = field(default_factory=PathErrorChoiceParams)

    def __post_init__(self) -> None:
        if self.model not in SPEED_CHOICE_MODELS:
            raise ConfigError(f'unknown speed_choice.model {self.model!r}; valid: '
                              f'{", ".join(SPEED_CHOICE_MODELS)}')
        object.__setattr__(self, 'weight_schedule', _schedule_rows(
            self.weight_schedule,
            f'weight_schedule rows must be (speed_mps, q_y, q_theta), all > 0, got '
            f'{self.weight_schedule!r}',
            lambda rows: f'weight_schedule has a speed twice: {self.weight_schedule!r}'))
        object.__setattr__(self, 'width_schedule', _schedule_rows(
            self.width_schedule,
            f'speed_choice.weight_widths_m, weight_width_q_y_factor and '
            f'weight_width_q_theta_factor must all be > 0, got rows {self.width_schedule!r}',
            lambda rows: f'speed_choice.weight_widths_m has a width twice: '
                         f'{[r[0] for r in rows]!r}'))
        missing = sorted(set(TABLE_2_1) - set(self.coefficients))
        if missing:
            raise ConfigError(f'speed-choice coefficients lack {", ".join(missing)}; give all '
                              f'of {", ".join(TABLE_2_1)} (eq. 2.3, Table 2.1)')
        for name in ('max_speed_mps', 'decel_mps2', 'time_constant_s', 'gain_speed_step_mps'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f'speed choice {name} must be > 0, got {v!r}')
        if not (np.isfinite(self.stability_margin) and 0.0 <= self.stability_margin < 1.0):
            raise ConfigError(f'speed choice stability_margin must be in [0, 1), got '
                              f'{self.stability_margin!r}')
        if not (np.isfinite(self.lookahead_s) and self.lookahead_s >= 0.0):
            raise ConfigError(f'speed choice lookahead_s must be >= 0, got '
                              f'{self.lookahead_s!r}')


def _schedule_rows(rows: tuple[tuple[float, float, float], ...], bad: str,
                   twice: Callable[[tuple[tuple[float, ...], ...]], str],
                   ) -> tuple[tuple[float, float, float], ...]:
    """A schedule's (key, a, b) rows as floats sorted by key: all finite and > 0, no key
    twice (the messages `bad` and `twice(rows)` say which keys of a file they were)."""
    out = tuple(tuple(float(v) for v in row) for row in rows)
    if any(len(r) != 3 or not all(np.isfinite(r)) or min(r) <= 0.0 for r in out):
        raise ConfigError(bad)
    if len({r[0] for r in out}) != len(out):
        raise ConfigError(twice(out))
    return tuple(sorted((r[0], r[1], r[2]) for r in out))


def profile_grid(road: Road, spacing_m: float = 1.0) -> FloatArray:
    """The distances a speed profile is tabulated at: `spacing_m` apart from the start."""
    if not (np.isfinite(spacing_m) and spacing_m > 0.0):
        raise ConfigError(f'spacing_m must be > 0, got {spacing_m!r}')
    n = int(np.ceil(road.length_m / spacing_m)) + 1
    return np.asarray(road.s_m[0] + spacing_m * np.arange(n), dtype=np.float64)


@dataclass(frozen=True, slots=True)
class SpeedProfile:
    """Allowed and target speed along a road (steps 1 and 2 of the module docstring).

    Attributes
    ----------
    s_m : (n,) ndarray
        Distances [m], `spacing_m` apart from the road's start.
    allowed_mps, target_mps : (n,) ndarray
        U_a and U_t [m/s].
    """

    s_m: FloatArray
    allowed_mps: FloatArray
    target_mps: FloatArray

    @classmethod
    def for_road(cls, road: Road, params: SpeedChoiceParams, *,
                 spacing_m: float = 1.0) -> SpeedProfile:
        """Build the profile of `road`.

        Parameters
        ----------
        road : Road
            The road.
        params : SpeedChoiceParams
            Speed choice.
        spacing_m : float, optional
            Grid spacing [m].

        Returns
        -------
        SpeedProfile
            The profile.
        """
        s = profile_grid(road, spacing_m)
        curv = np.abs(road.curvature_at(s))
        with np.errstate(divide='ignore'):
            radius = np.reciprocal(curv)
        allowed = surface_speed_mps(radius, road.width_at(s), params.coefficients)
        return cls.from_allowed(s, allowed, params)

    @classmethod
    def from_allowed(cls, s_m: FloatArray, allowed_mps: FloatArray,
                     params: SpeedChoiceParams) -> SpeedProfile:
        """The profile of an allowed speed on a uniform grid (capped at ``max_speed_mps``,
        the braking envelope of ``decel_mps2`` brought forward from each slower part)."""
        allowed = np.maximum(np.minimum(allowed_mps, params.max_speed_mps),
                             STANDSTILL_SPEED_MPS)
        target = allowed.copy()
        step = 2.0 * params.decel_mps2 * (float(s_m[1] - s_m[0]) if s_m.size > 1 else 1.0)
        for i in range(s_m.size - 2, -1, -1):   # the braking envelope, from the end back
            target[i] = min(target[i], math.sqrt(target[i + 1] ** 2 + step))
        return cls(s_m, allowed, target)

    def target_at(self, s_m: float) -> float:
        """U_t at `s_m` (held beyond the ends) [m/s]."""
        return float(np.interp(s_m, self.s_m, self.target_mps))


def pedal_command(speed_mps: float, s_m: float, profile: SpeedProfile,
                  params: SpeedChoiceParams,
                  vehicle: VehicleParams = DEFAULT_VEHICLE) -> tuple[float, float]:
    """Step 3 of the module docstring: the pedals for the vehicle at `s_m` doing `speed_mps`.

    Parameters
    ----------
    speed_mps : float
        U [m/s].
    s_m : float
        Distance along the road [m].
    profile : SpeedProfile
        The road's target speeds.
    params : SpeedChoiceParams
        Look-ahead and time constant.
    vehicle : VehicleParams, optional
        The vehicle (Appendix B) whose eq. B.1 is inverted.

    Returns
    -------
    tuple of float
        ``(throttle_ratio, brake_ratio)``, each in [0, 1], at most one non-zero.
    """
    u = max(float(speed_mps), 0.0)
    ref = profile.target_at(s_m + u * params.lookahead_s)
    accel = (ref - u) / params.time_constant_s
    roll = vehicle.rolling_resistance_n * min(u / STANDSTILL_SPEED_MPS, 1.0)
    force = vehicle.mass_kg * accel + vehicle.drag_coefficient_kgpm * u * u + roll
    phi = float(np.clip(force * max(u, STANDSTILL_SPEED_MPS) / vehicle.max_power_w, -1.0, 1.0))
    return max(phi, 0.0), max(-phi, 0.0)


def scheduled_weights(speed_mps: float,
                      schedule: tuple[tuple[float, float, float], ...]) -> tuple[float, float]:
    """{q_y, q_theta} at `speed_mps`, log-linear in speed through `schedule`'s rows.

    Parameters
    ----------
    speed_mps : float
        U [m/s].
    schedule : tuple of (speed_mps, q_y, q_theta)
        At least one row, sorted by speed; one row gives constant weights.

    Returns
    -------
    tuple of float
        ``(q_y, q_theta)``; beyond the first and last rows the end segments are extended.
    """
    if not schedule:
        raise ConfigError('scheduled_weights needs at least one (speed_mps, q_y, q_theta) row')
    if len(schedule) == 1:
        return schedule[0][1], schedule[0][2]
    speeds = np.array([r[0] for r in schedule])
    i = int(np.clip(np.searchsorted(speeds, speed_mps) - 1, 0, speeds.size - 2))
    (u0, qy0, qt0), (u1, qy1, qt1) = schedule[i], schedule[i + 1]
    f = (float(speed_mps) - u0) / (u1 - u0)
    return float(qy0 * (qy1 / qy0) ** f), float(qt0 * (qt1 / qt0) ** f)


def design_speed_mps(speed_mps: float, params: SpeedChoiceParams, *,
                     minimum_mps: float = 5.0) -> float:
    """The speed band centre the steering gains are designed for at `speed_mps`.

    Parameters
    ----------
    speed_mps : float
        U [m/s].
    params : SpeedChoiceParams
        Its ``gain_speed_step_mps`` is the band width.
    minimum_mps : float, optional
        No design below this speed (the preview spacing U T must stay useful) [m/s].

    Returns
    -------
    float
        The nearest multiple of the band width, at least `minimum_mps` [m/s].
    """
    step = params.gain_speed_step_mps
    return max(minimum_mps, step * round(float(speed_mps) / step))


class FreeSpeedDriver:
    """A virtual driver for free-speed trials: scheduled LQR steering plus pedals.

    Parameters
    ----------
    params : VirtualDriverParams
        Steering model, weights, delay and noise (as for fixed-speed trials).
    speed_choice : SpeedChoiceParams
        How the speed is chosen.
    road : Road
        The road (the driver previews it, as a subject sees it).
    vehicle : VehicleParams, optional
        The vehicle the driver has learnt.
    rng : numpy.random.Generator, optional
        Steering-noise source (needed when the noise RMS is > 0 and no `noise_source`).
    noise_source : callable, optional
        Returns the next eta sample.
    experience : PathErrorExperience, optional
        ``speed_choice.model == 'path_error'``: the experience so far (learnt in place);
        default: read from ``experience_file`` if set, else a new one.

    Notes
    -----
    The steering gains are designed for the centre of the current speed band
    (`design_speed_mps`) and re-designed, keeping the delay line, when the speed leaves the
    band by more than 60 % of its width (hysteresis, so noise at a band edge does not
    switch back and forth). Designs are cached per band. At construction every band up to
    ``max_speed_mps`` is designed and checked for stability; `stable_speed_mps` is the
    highest stable band below the first unstable one, and the target never exceeds it.
    """

    def __init__(self, params: VirtualDriverParams, speed_choice: SpeedChoiceParams,
                 road: Road, vehicle: VehicleParams = DEFAULT_VEHICLE, *,
                 rng: np.random.Generator | None = None,
                 noise_source: Callable[[], float] | None = None,
                 experience: PathErrorExperience | None = None) -> None:
        self.params, self.speed_choice, self.vehicle = params, speed_choice, vehicle
        self._rng, self._noise_source = rng, noise_source
        self._gains: dict[tuple[float, float, float], DriverGains] = {}
        self._steering: LqrPreviewDriver | None = None
        self.design_speed_mps = 0.0
        self._factors = (1.0, 1.0)
        self.redesigns = 0
        # with a width schedule every lane width of the road has its own designs
        self._widths: tuple[float | None, ...] = (
            tuple(sorted({float(w) for w in road.width_m})) if speed_choice.width_schedule
            else (None,))
        self.stable_speed_mps = min(self._stability_limit(w) for w in self._widths)
        self._capped = replace(speed_choice, max_speed_mps=min(speed_choice.max_speed_mps,
                                                               self.stable_speed_mps))
        self.chooser: PathErrorSpeedChooser | None = None
        if speed_choice.model == 'path_error':
            pe = speed_choice.path_error
            if experience is None and pe.experience_file:
                experience = PathErrorExperience.open_file(pe.experience_file, pe)
            self.chooser = PathErrorSpeedChooser(
                params, pe, road, vehicle, gains_for=self._design,
                speeds_mps=self._bands(self._capped.max_speed_mps), experience=experience,
                vehicle_width_m=vehicle.vehicle_width_m)
            self._grid = profile_grid(road)
            self.profile = self._path_error_profile()
        else:
            self.profile = SpeedProfile.for_road(road, self._capped)

    def _bands(self, up_to_mps: float) -> FloatArray:
        """The design speeds (band centres) from the lowest to `up_to_mps`, each as
        `design_speed_mps` gives it, so the stability check, the path-error candidates and
        `schedule` share one design per band."""
        sc = self.speed_choice
        first = design_speed_mps(0.0, sc)
        n = int(np.floor((up_to_mps - first) / sc.gain_speed_step_mps + 1e-9)) + 1
        return np.array([design_speed_mps(first + k * sc.gain_speed_step_mps, sc)
                         for k in range(max(n, 0))], dtype=np.float64)

    def _path_error_profile(self) -> SpeedProfile:
        """Straights at the cap, each curve (its transitions too) at its chosen speed."""
        assert self.chooser is not None
        s = self._grid
        allowed = np.full(s.size, self._capped.max_speed_mps)
        for a, b, u in self.chooser.curve_speeds():
            allowed[(s >= a) & (s <= b)] = u
        return SpeedProfile.from_allowed(s, allowed, self._capped)

    def observe(self, s_p0_m: float, y_p0_m: float, speed_mps: float) -> None:
        """One driver instant seen by the path-error speed choice (nothing otherwise): a
        curve just passed is learnt from and the remaining curves' speeds re-chosen."""
        if self.chooser is not None and self.chooser.observe(s_p0_m, y_p0_m, speed_mps):
            self.profile = self._path_error_profile()

    def width_factors(self, width_m: float | None) -> tuple[float, float]:
        """The section-5.5 factors on {q_y, q_theta} on a lane of `width_m` (1, 1 without
        a width schedule)."""
        ws = self.speed_choice.width_schedule
        if not ws or width_m is None:
            return 1.0, 1.0
        w = min(max(float(width_m), ws[0][0]), ws[-1][0])   # held beyond the end rows
        return scheduled_weights(w, ws)   # log-linear in width between them

    def _design(self, u_d: float, width_m: float | None = None) -> DriverGains:
        key = (u_d, *self.width_factors(width_m))
        if key not in self._gains:
            driver = self.params.driver
            q_y, q_theta = driver.q_y, driver.q_theta
            if self.speed_choice.weight_schedule:
                q_y, q_theta = scheduled_weights(u_d, self.speed_choice.weight_schedule)
            if key[1:] != (1.0, 1.0) or self.speed_choice.weight_schedule:
                driver = driver.replace(q_y=q_y * key[1], q_theta=q_theta * key[2])
            self._gains[key] = driver_gains(driver, u_d, self.vehicle)
        return self._gains[key]

    def _stability_limit(self, width_m: float | None = None) -> float:
        sc = self.speed_choice
        limit = 1.0 - sc.stability_margin
        stable, unstable_found = 0.0, False
        for u in self._bands(sc.max_speed_mps):
            with warnings.catch_warnings():   # bands never driven need not warn
                warnings.simplefilter('ignore', DriverSimWarning)
                gains = self._design(float(u), width_m)
            loop = closed_loop_stability(gains,
                                         loop_delay_steps=self.params.loop_delay_steps,
                                         vehicle=self.vehicle)
            if loop.spectral_radius >= limit:
                unstable_found = True
                break
            stable = float(u)
        if stable == 0.0:
            lane = '' if width_m is None else f' (weights of the {width_m:g} m lane)'
            raise ConfigError(f'{self.params.driver.model} with these weights{lane} and a '
                              f'{self.params.loop_delay_s} s delay is not stable even at '
                              f'{design_speed_mps(0.0, sc):g} m/s on this vehicle; lower the '
                              'weights or the delay')
        return stable if unstable_found else sc.max_speed_mps

    def schedule(self, speed_mps: float, width_m: float | None = None) -> float:
        """Pick (and if needed design) the steering gains for `speed_mps` (and, with a
        width schedule, the lane's `width_m`); returns the design speed, which also sets
        the preview spacing ``U_d T``."""
        step = self.speed_choice.gain_speed_step_mps
        factors = self.width_factors(width_m)
        if (self._steering is not None and factors == self._factors
                and abs(speed_mps - self.design_speed_mps) <= 0.6 * step):
            return self.design_speed_mps
        u_d = design_speed_mps(speed_mps, self.speed_choice)
        self._factors = factors
        gains = self._design(u_d, width_m)
        if self._steering is None:
            self._steering = LqrPreviewDriver(self.params, u_d, self.vehicle, rng=self._rng,
                                              noise_source=self._noise_source, gains=gains)
        else:
            self._steering.retune(u_d, self.vehicle, gains=gains)
            self.redesigns += 1
        self.design_speed_mps = u_d
        return u_d

    def steer(self, lateral_velocity_mps: float, yaw_rate_radps: float,
              preview_offsets_m: npt.ArrayLike) -> DriverStep:
        """The steering sample (after `schedule` for this sample's speed)."""
        if self._steering is None:
            raise ConfigError('call schedule(speed_mps) before steer()')
        return self._steering.steer(lateral_velocity_mps, yaw_rate_radps, preview_offsets_m)

    def pedals(self, speed_mps: float, s_m: float) -> tuple[float, float]:
        """``(throttle_ratio, brake_ratio)`` for the vehicle at `s_m` doing `speed_mps`."""
        return pedal_command(speed_mps, s_m, self.profile, self.speed_choice, self.vehicle)
