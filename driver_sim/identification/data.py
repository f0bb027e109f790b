# SPDX-License-Identifier: Apache-2.0
"""One trial's measured driver inputs and output at the model period T (Odhams 2006, 4.1.2).

The direct method (eqs. 4.9-4.11) feeds the *measured* inputs of the driver (preview
offsets y_p, vehicle states v and omega, and for some models the measured steer) to a
model driver and compares its output with the measured steering-wheel angle delta.
`IdentificationData` holds those signals, sampled at T (0.05 s), one row per sample, with
the timing of ``docs/design.md`` ("Timing semantics"): row k holds what the driver saw at
``t = kT`` and the wheel angle it produced at that instant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.core.closed_loop import SimulationResult
from driver_sim.core.nms import NmsParams, nms_lead_state_space
from driver_sim.core.vehicle_model import discretize_zoh
from driver_sim.errors import ConfigError

__all__ = ['IdentificationData', 'from_simulation']

FloatArray = npt.NDArray[np.float64]

_SERIES = ('steer_wheel_angle_rad', 'steer_wheel_rate_radps', 'lateral_velocity_mps',
           'yaw_rate_radps')


def _frozen(values: npt.ArrayLike) -> FloatArray:
    arr = np.array(values, dtype=float)      # a private copy
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, slots=True)
class IdentificationData:
    """Measured signals of one trial, at the model sample period.

    Attributes
    ----------
    steer_wheel_angle_rad : (n,) ndarray
        delta, the measured steering-wheel angle [rad].
    steer_wheel_rate_radps : (n,) ndarray
        d delta / dt [rad/s] (the "gradient" fed to G_VI-G_VIII, section 5.1.3).
    lateral_velocity_mps : (n,) ndarray
        v [m/s].
    yaw_rate_radps : (n,) ndarray
        omega [rad/s].
    preview_offsets_m : (n, n_p + 1) ndarray
        y_p0..y_pn seen at each sample (``core.preview.preview_offsets``, spacing U T) [m].
    speed_mps : float
        U [m/s], > 0.
    sample_period_s : float
        T [s], > 0 (the driver models' 0.05 s).
    nms_states : (n, 2) ndarray or None
        The driver's *internal* NMS states [delta, delta_dot] [rad, rad/s]. Only a
        simulation knows them (thesis chapter 4 validation); None for measured data.
    s_m : (n,) ndarray or None
        Where along the road each sample is, S_p0 (eq. 3.29) [m], when known (a bag):
        figures draw against it. Not used by the numerics.
    metadata : dict
        Free-form description (source, seed, subject, ...); not used by the numerics.

    Raises
    ------
    ConfigError
        On mismatched lengths, non-finite values or bad scalars; the message names the
        signal and its shape.
    """

    steer_wheel_angle_rad: FloatArray
    steer_wheel_rate_radps: FloatArray
    lateral_velocity_mps: FloatArray
    yaw_rate_radps: FloatArray
    preview_offsets_m: FloatArray
    speed_mps: float
    sample_period_s: float
    nms_states: FloatArray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    s_m: FloatArray | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.speed_mps) and self.speed_mps > 0.0):
            raise ConfigError(f'speed_mps must be finite and > 0, got {self.speed_mps!r}')
        if not (np.isfinite(self.sample_period_s) and 0.0 < self.sample_period_s <= 0.5):
            raise ConfigError(f'sample_period_s must be in (0, 0.5], got '
                              f'{self.sample_period_s!r}; resample the trial to the model '
                              'period (0.05 s)')
        object.__setattr__(self, 'speed_mps', float(self.speed_mps))
        object.__setattr__(self, 'sample_period_s', float(self.sample_period_s))
        n = None
        for name in _SERIES:
            arr = _frozen(getattr(self, name))
            if arr.ndim != 1:
                raise ConfigError(f'{name} must be one-dimensional, got shape {arr.shape}')
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise ConfigError(f'{name} has {arr.shape[0]} samples but '
                                  f'steer_wheel_angle_rad has {n}; all signals must share '
                                  'one time base')
            object.__setattr__(self, name, arr)
        assert n is not None
        yp = _frozen(self.preview_offsets_m)
        if yp.ndim != 2 or yp.shape[0] != n or yp.shape[1] < 3:
            raise ConfigError(f'preview_offsets_m must have shape (n, n_p + 1) = ({n}, >= 3), '
                              f'got {yp.shape}')
        object.__setattr__(self, 'preview_offsets_m', yp)
        if self.nms_states is not None:
            ns = _frozen(self.nms_states)
            if ns.shape != (n, 2):
                raise ConfigError(f'nms_states must have shape ({n}, 2), got {ns.shape}')
            object.__setattr__(self, 'nms_states', ns)
        if self.s_m is not None:
            sm = _frozen(self.s_m)
            if sm.shape != (n,):
                raise ConfigError(f's_m must have shape ({n},), got {sm.shape}')
            object.__setattr__(self, 's_m', sm)
        for name in (*_SERIES, 'preview_offsets_m', 'nms_states', 's_m'):
            arr = getattr(self, name)
            if arr is not None and not np.all(np.isfinite(arr)):
                bad = int(np.sum(~np.isfinite(arr)))
                raise ConfigError(f'{name} has {bad} non-finite values; cut the trial or '
                                  'interpolate the gaps before identifying')
        object.__setattr__(self, 'metadata', dict(self.metadata))

    @property
    def n_samples(self) -> int:
        """n, the number of samples."""
        return int(self.steer_wheel_angle_rad.shape[0])

    @property
    def preview_points(self) -> int:
        """n_p of the stored preview (columns - 1)."""
        return int(self.preview_offsets_m.shape[1] - 1)

    @property
    def duration_s(self) -> float:
        """n T [s]."""
        return self.n_samples * self.sample_period_s


def _internal_nms_states(nms_input_rad: FloatArray, nms: NmsParams,
                         sample_period_s: float) -> FloatArray:
    """States [delta, delta_dot] of N(q) driven from rest by the held NMS input."""
    A, B, _, _ = nms_lead_state_space(nms)
    Ad, Bd = discretize_zoh(A, B, sample_period_s)
    x = np.zeros(2)
    out = np.empty((nms_input_rad.shape[0], 2))
    for k, d in enumerate(nms_input_rad):
        out[k] = x
        x = Ad @ x + Bd[:, 0] * d
    return out


def from_simulation(result: SimulationResult, *, skip_s: float = 10.0,
                    nms: NmsParams | None = None,
                    metadata: dict[str, Any] | None = None) -> IdentificationData:
    """Identification data from a closed-loop simulation.

    Parameters
    ----------
    result : SimulationResult
        From ``core.closed_loop.simulate_closed_loop``.
    skip_s : float, optional
        Leave out the first `skip_s` seconds (the warm-up of section 5.1.2); 0 keeps all.
    nms : NmsParams, optional
        The simulated driver's NMS (``DriverParams.nms``). When given, its internal states
        are rebuilt from ``result.nms_input_rad`` (exact: the simulation starts it from
        rest and holds its input over each step) and stored in ``nms_states``, the
        "true" states of the chapter-4 validation.
    metadata : dict, optional
        Stored with the data; ``source``, ``skip_s`` and ``speed_mps`` are added.

    Returns
    -------
    IdentificationData
        Rows from `skip_s` on.

    Raises
    ------
    ConfigError
        If `skip_s` is negative or leaves no samples.
    """
    T = float(result.sample_period_s)
    n = int(result.time_s.shape[0])
    if not (np.isfinite(skip_s) and skip_s >= 0.0):
        raise ConfigError(f'skip_s must be >= 0, got {skip_s!r}')
    k0 = int(np.ceil(skip_s / T - 1e-9))
    if k0 >= n:
        raise ConfigError(f'skip_s={skip_s} s leaves no samples of a {n * T:.1f} s run; '
                          'simulate longer or reduce skip_s')
    states = None
    if nms is not None:
        states = _internal_nms_states(np.asarray(result.nms_input_rad, dtype=float), nms,
                                      T)[k0:]
    meta = {'source': 'simulation', 'skip_s': float(skip_s),
            'speed_mps': float(result.speed_mps)}
    meta.update(metadata or {})
    return IdentificationData(
        steer_wheel_angle_rad=result.steer_wheel_angle_rad[k0:],
        steer_wheel_rate_radps=result.steer_wheel_rate_radps[k0:],
        lateral_velocity_mps=result.lateral_velocity_mps[k0:],
        yaw_rate_radps=result.yaw_rate_radps[k0:],
        preview_offsets_m=result.preview_offsets_m[k0:],
        speed_mps=result.speed_mps, sample_period_s=T, nms_states=states, metadata=meta)
