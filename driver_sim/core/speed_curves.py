# SPDX-License-Identifier: Apache-2.0
"""A drive reduced to one observation per curve, Odhams (2006) section 2.2.

The chapter-2 analysis reduces each 180-degree curve to one observation: the mean speed
``mu(U_cc)`` and lateral acceleration ``Gamma_cc`` in its constant-radius part (the
150-degree arc of section 2.1.7), with the curve's radius R and lane width W, and the
lateral-error samples recorded there. The speed-choice models (`core.speed_models`) and the
path-error hypothesis (`core.path_error`) are fitted to these observations.

Symbols: U speed [m/s], R radius [m], W lane width [m], W_v = 2 m vehicle width,
Gamma lateral acceleration [m/s^2].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from driver_sim.core.road import Road
from driver_sim.errors import ConfigError

__all__ = [
    'VEHICLE_WIDTH_M',
    'CurveObservation',
    'constant_radius_sections',
    'curve_column',
    'curve_observations',
]

FloatArray = npt.NDArray[np.float64]

#: Vehicle width W_v of the lane-departure test [m] (section 2.1.6).
VEHICLE_WIDTH_M = 2.0


@dataclass(frozen=True, slots=True)
class CurveObservation:
    """One curve's constant-radius part as the chapter-2 analysis uses it.

    Attributes
    ----------
    radius_m, width_m : float
        R and W.
    mean_speed_mps : float
        mu(U_cc), the time-mean speed in the constant-radius part.
    lateral_accel_mps2 : float
        Gamma_cc, the modulus of the time-mean lateral acceleration there.
    lateral_error_m : (n,) ndarray
        The lateral-error samples there (signed, positive left).
    s_start_m, s_end_m : float
        Where the constant-radius part is on the road.
    direction : int
        +1 left-hand, -1 right-hand curve.
    """

    radius_m: float
    width_m: float
    mean_speed_mps: float
    lateral_accel_mps2: float
    lateral_error_m: FloatArray = field(repr=False)
    s_start_m: float = 0.0
    s_end_m: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        for name in ('radius_m', 'width_m', 'mean_speed_mps'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f'CurveObservation {name} must be finite and > 0, got '
                                  f'{v!r}; was the curve driven (speed > 0)?')

    def lateral_error_percentile_m(self, percentile: float) -> float:
        """The `percentile` [0, 100] of |lateral error| in this curve [m]."""
        if self.lateral_error_m.size == 0:
            return float('nan')
        return float(np.percentile(np.abs(self.lateral_error_m), percentile))

def constant_radius_sections(road: Road, *, min_length_m: float = 20.0,
                             rtol: float = 1e-6) -> list[dict[str, float]]:
    """The constant-radius parts of a road's curves (the 150-degree arcs of section 2.1.7).

    Parameters
    ----------
    road : Road
        Any road; runs of consecutive segments with the same non-zero curvature count.
    min_length_m : float, optional
        Shorter runs are ignored [m] (a transition's short arcs never qualify).
    rtol : float, optional
        Relative curvature tolerance within a run.

    Returns
    -------
    list of dict
        In road order: ``s_start_m``, ``s_end_m``, ``radius_m``, ``width_m``, ``direction``.
    """
    k = road.curvature_1pm
    out: list[dict[str, float]] = []
    i = 0
    while i < k.size:
        j = i
        if k[i] != 0.0:
            while j + 1 < k.size and abs(k[j + 1] - k[i]) <= rtol * abs(k[i]):
                j += 1
        s0, s1 = float(road.s_m[i]), float(road.s_m[j + 1])
        if k[i] != 0.0 and s1 - s0 >= min_length_m:
            out.append({'s_start_m': s0, 's_end_m': s1, 'radius_m': float(1.0 / abs(k[i])),
                        'width_m': float(road.width_m[i]), 'direction': int(np.sign(k[i]))})
        i = j + 1
    return out

def curve_observations(road: Road, s_m: npt.ArrayLike, speed_mps: npt.ArrayLike,
                       lateral_error_m: npt.ArrayLike, *,
                       yaw_rate_radps: npt.ArrayLike | None = None,
                       min_samples: int = 10) -> list[CurveObservation]:
    """Reduce a drive to one `CurveObservation` per constant-radius section (section 2.2).

    Parameters
    ----------
    road : Road
        The road driven.
    s_m, speed_mps, lateral_error_m : (n,) array_like
        Distance along the road of the perpendicular foot, U and lateral error, sampled
        uniformly in time (so plain means are time means).
    yaw_rate_radps : (n,) array_like, optional
        omega; Gamma_cc is then |mean(U omega)| (what the vehicle did; the mean before the
        modulus, so steering noise does not rectify into it), otherwise mean U^2 / R.
    min_samples : int, optional
        Sections driven with fewer samples (not reached) are left out.

    Returns
    -------
    list of CurveObservation
        In road order.

    Raises
    ------
    ConfigError
        If the arrays differ in length.
    """
    s = np.asarray(s_m, dtype=float)
    u = np.asarray(speed_mps, dtype=float)
    e = np.asarray(lateral_error_m, dtype=float)
    r = None if yaw_rate_radps is None else np.asarray(yaw_rate_radps, dtype=float)
    if not (s.shape == u.shape == e.shape and (r is None or r.shape == s.shape)):
        raise ConfigError(f's_m, speed_mps, lateral_error_m (and yaw_rate_radps) must have '
                          f'one shape, got {s.shape}, {u.shape}, {e.shape}')
    out = []
    for sec in constant_radius_sections(road):
        sel = (s >= sec['s_start_m']) & (s < sec['s_end_m'])
        if int(sel.sum()) < min_samples:
            continue
        gamma = (abs(np.mean(u[sel] * r[sel])) if r is not None
                 else np.mean(u[sel] ** 2) / sec['radius_m'])
        out.append(CurveObservation(
            radius_m=sec['radius_m'], width_m=sec['width_m'],
            mean_speed_mps=float(np.mean(u[sel])), lateral_accel_mps2=float(gamma),
            lateral_error_m=e[sel].copy(), s_start_m=sec['s_start_m'],
            s_end_m=sec['s_end_m'], direction=int(sec['direction'])))
    return out


def curve_column(curves: Sequence[CurveObservation], name: str) -> FloatArray:
    """One attribute of every curve as an array (``'radius_m'``, ``'mean_speed_mps'``, ...).

    Parameters
    ----------
    curves : sequence of CurveObservation
        The curves, in any order.
    name : str
        A float attribute of `CurveObservation`.

    Returns
    -------
    (n,) ndarray
        ``getattr(c, name)`` for each curve, in the order given.
    """
    return np.array([getattr(c, name) for c in curves], dtype=float)
