# SPDX-License-Identifier: Apache-2.0
"""The path error an LQR preview driver should expect, analytically (thesis 2.3, 6.3.4).

The speed-choice hypothesis of section 2.3 (Figure 2.16) has the driver predict its path
error ``rho_95(y_p0)`` on a curve from its speed and the curve's curvature. For a virtual
driver of chapter 3 that prediction can be made exactly, without simulating: linearised
about the road (`stability.closed_loop_system`, small lateral and heading errors in
intrinsic coordinates), the driver-vehicle loop at speed U is

    z(k+1) = A z(k) + B_road r(k) + b_kappa kappa(k) + b_eta eta(k),    y(k) = z_y(k)

with r(k) the road's own shape at the preview points. The preview algorithm (eq. 3.33)
sums chord angles, so r is linear in the road's heading::

    r_i(k) = U T sum_{j=1..i} (psi(S_k + (j - 1/2) U T) - psi(S_k))

(``kappa (i U T)^2 / 2`` on an arc), and ``kappa(k)`` is the mean curvature over the step.
The noise ``eta = g H(q) e`` (`noise.noise_filter`, unit-variance white e, g scaling to
the driver's Xi(eta)) is appended to z as its filter's states. Then

* the **mean** lateral error is the noise-free response: on a constant curvature the
  steady state ``z = (I - A)^-1 (B_road r + b_kappa kappa)`` (the preview controller's
  offset on a curve), and through a curve's transitions the same system stepped along the
  road (`PathErrorPredictor.along_road`);
* the **variance** is the stationary covariance of the noise-driven loop, the discrete
  Lyapunov equation ``P = F P F' + G G'`` (independent of the road, in the linearisation);
* hence y ~ N(mu, sigma^2) at each instant and ``rho_lambda(|y|)`` is the folded normal's
  percentile (`folded_normal_percentile`), or, along a curve, the percentile of the
  mixture of the instants' normals (`mixture_percentile`), which is what the chapter-2
  analysis measures over a constant-radius section (`speed_curves.curve_observations`);
* the steady-state lateral acceleration is ``Gamma = U^2 |kappa|``.

A loop that is unstable at U (spectral radius >= 1) has no stationary error: its
prediction is infinite, and `PathErrorPrediction.stable` says so (never a NaN).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.lqr_preview import DriverGains, driver_gains
from driver_sim.core.noise import noise_filter, white_noise_scale
from driver_sim.core.road import Road
from driver_sim.core.stability import ClosedLoopSystem, closed_loop_system
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError

__all__ = [
    'PathErrorPrediction',
    'PathErrorPredictor',
    'RoadPathError',
    'folded_normal_percentile',
    'mixture_percentile',
    'preview_road_offsets',
]

FloatArray = npt.NDArray[np.float64]

#: Spectral radius at or above which a loop counts as unstable (no stationary error).
UNSTABLE_RADIUS = 1.0 - 1e-9


def _check_percentile(percentile: float) -> float:
    if not (np.isfinite(percentile) and 0.0 < percentile < 100.0):
        raise ConfigError(f'the path-error percentile lambda must be in (0, 100), got '
                          f'{percentile!r} (the thesis uses 95)')
    return float(percentile)


def folded_normal_percentile(mean_m: npt.ArrayLike, std_m: npt.ArrayLike,
                             percentile: float) -> FloatArray:
    """``rho_lambda(|y|)`` for ``y ~ N(mean, std^2)``, elementwise.

    Solves ``Phi((x - mu) / s) - Phi((-x - mu) / s) = lambda / 100`` by bisection (60
    halvings, vectorised); ``std = 0`` gives ``|mean|``, an infinite std infinity.

    Parameters
    ----------
    mean_m, std_m : array_like
        mu and sigma [m], broadcast together.
    percentile : float
        lambda in (0, 100).

    Returns
    -------
    ndarray
        The percentile of |y| [m].
    """
    return mixture_percentile(np.asarray(mean_m, dtype=float)[..., None], std_m, percentile)


def mixture_percentile(means_m: npt.ArrayLike, std_m: npt.ArrayLike,
                       percentile: float) -> FloatArray:
    """``rho_lambda(|y|)`` of an equal-weight mixture of ``N(mean_j, std^2)`` (last axis).

    The lateral-error samples of a curve driven at one speed are instants j with their
    own mean (the noise-free path) and the loop's stationary std; pooled, their |y| has
    the mixture's distribution.

    Parameters
    ----------
    means_m : array_like
        mu_j [m]; the mixture runs over the last axis.
    std_m : array_like
        sigma [m], broadcast against ``means_m[..., 0]``.
    percentile : float
        lambda in (0, 100).

    Returns
    -------
    ndarray
        The percentile of |y| [m], shape ``means_m.shape[:-1]``.
    """
    ndtr = importlib.import_module('scipy.special').ndtr   # on first use: the virtual
    # driver node imports this module, and scipy.special takes ~0.7 s to load
    lam = _check_percentile(percentile) / 100.0
    mu = np.abs(np.asarray(means_m, dtype=float))
    sd = np.broadcast_to(np.asarray(std_m, dtype=float), mu.shape[:-1]).copy()
    out = np.full(mu.shape[:-1], np.inf)
    finite = np.isfinite(sd) & np.all(np.isfinite(mu), axis=-1)
    exact = finite & (sd <= 0.0)
    if np.any(exact):   # no noise: the percentile of the |means| themselves
        out[exact] = np.quantile(mu[exact], lam, axis=-1, method='inverted_cdf')
    live = finite & (sd > 0.0)
    if np.any(live):
        m, s = mu[live], sd[live][..., None]
        lo = np.zeros(m.shape[0])
        hi = m.max(axis=-1) + 10.0 * s[:, 0]
        for _ in range(60):
            x = 0.5 * (lo + hi)
            cdf = np.mean(ndtr((x[:, None] - m) / s) - ndtr((-x[:, None] - m) / s), axis=-1)
            below = cdf < lam
            lo, hi = np.where(below, x, lo), np.where(below, hi, x)
        out[live] = 0.5 * (lo + hi)
    return out


def preview_road_offsets(road: Road, s_m: npt.ArrayLike, speed_mps: float,
                         sample_period_s: float, preview_points: int) -> FloatArray:
    """The road's shape at the preview points seen from the spine at `s_m` (eq. 3.33).

    ``r_i = U T sum_{j=1..i} (psi(S + (j - 1/2) U T) - psi(S))``: what `preview.
    preview_offsets` returns for a vehicle on the spine, aligned with it (each chord's
    angle is the heading at its middle, exactly so on the road's arcs).

    Parameters
    ----------
    road : Road
        The road.
    s_m : (m,) array_like
        Where the vehicle is [m].
    speed_mps, sample_period_s : float
        U and T (the points are ``U T`` apart).
    preview_points : int
        n_p.

    Returns
    -------
    (m, n_p + 1) ndarray
        r_0 (= 0) .. r_n [m], positive to the left.
    """
    s = np.asarray(s_m, dtype=float)
    ut = float(speed_mps) * float(sample_period_s)
    mid = s[:, None] + ut * (np.arange(1, preview_points + 1) - 0.5)[None, :]
    psi0 = road.heading_at(s)
    chord = np.asarray(road.heading_at(mid.ravel())).reshape(mid.shape) - psi0[:, None]
    return np.column_stack([np.zeros(s.size), ut * np.cumsum(chord, axis=1)])


@dataclass(frozen=True, slots=True)
class PathErrorPrediction:
    """A driver's steady-state path error at one speed on one constant curvature.

    Attributes
    ----------
    speed_mps : float
        U [m/s].
    curvature_1pm : float
        kappa [1/m] (positive left; 0 a straight).
    mean_m : float
        The steady-state lateral error [m] (positive left; inf when unstable).
    std_m : float
        Its stationary standard deviation under the driver's noise [m].
    lateral_accel_mps2 : float
        Gamma = U^2 |kappa| [m/s^2].
    stable : bool
        False when the loop at U is unstable (mean and std are then infinite).
    """

    speed_mps: float
    curvature_1pm: float
    mean_m: float
    std_m: float
    lateral_accel_mps2: float
    stable: bool

    def percentile_m(self, percentile: float = 95.0) -> float:
        """rho_lambda(|y_p0|) [m] (inf when unstable)."""
        return float(folded_normal_percentile(self.mean_m, self.std_m, percentile))


@dataclass(frozen=True, slots=True)
class RoadPathError:
    """The predicted lateral error along a stretch of road driven at one speed.

    Attributes
    ----------
    s_m : (m,) ndarray
        Where the vehicle is at each driver instant [m] (``U T`` apart).
    mean_m : (m,) ndarray
        Noise-free lateral error there [m].
    std_m : float
        The stationary standard deviation [m].
    stable : bool
        False when the loop is unstable (the means are then infinite).
    """

    s_m: FloatArray
    mean_m: FloatArray
    std_m: float
    stable: bool

    def percentile_m(self, percentile: float = 95.0, *, s_from_m: float = -math.inf,
                     s_to_m: float = math.inf) -> float:
        """rho_lambda(|y|) of the instants with ``s_from <= s < s_to`` pooled [m]."""
        sel = (self.s_m >= s_from_m) & (self.s_m < s_to_m)
        if not np.any(sel):
            raise ConfigError(f'no predicted instant lies in [{s_from_m}, {s_to_m}) m')
        return float(mixture_percentile(self.mean_m[sel], self.std_m, percentile))


@dataclass(slots=True)
class _Loop:
    system: ClosedLoopSystem
    stable: bool
    std_m: float
    solve: Callable[[FloatArray], FloatArray] = field(repr=False)


class PathErrorPredictor:
    """Predicted path error of one virtual driver at any speed (module docstring).

    Parameters
    ----------
    params : VirtualDriverParams
        The driver: model, weights, delay, noise (its RMS and colour) and noise entry.
    vehicle : VehicleParams, optional
        The vehicle driven (and learnt).
    nms_coupling : {'continuous', 'held'}, optional
        As in `closed_loop.simulate_closed_loop`.
    gains_for : callable, optional
        ``speed_mps -> DriverGains``; the gains the driver uses at a speed (e.g. a
        free-speed driver's scheduled, cached designs). Default: designed at that speed.

    Notes
    -----
    Each speed's loop (its matrices, the Lyapunov solution and the LU factors of
    ``I - A``) is computed once and cached, so a speed grid over many curves costs one
    design and one Lyapunov solve per speed and microseconds per curve.
    """

    def __init__(self, params: VirtualDriverParams, *,
                 vehicle: VehicleParams = DEFAULT_VEHICLE, nms_coupling: str = 'continuous',
                 gains_for: Callable[[float], DriverGains] | None = None) -> None:
        self.params, self.vehicle, self.nms_coupling = params, vehicle, nms_coupling
        self._gains_for = gains_for or (lambda u: driver_gains(params.driver, u, vehicle,
                                                               warn=False))
        self._loops: dict[float, _Loop] = {}
        T = params.driver.sample_period_s
        b, a = noise_filter(params.noise, T)
        n = max(len(a), len(b))   # equal lengths: b(z^-1)/a(z^-1) = b(z)/a(z)
        bb, aa = np.pad(b, (0, n - len(b))), np.pad(a, (0, n - len(a)))
        tf2ss = importlib.import_module('scipy.signal').tf2ss   # slow import: on first use
        self._noise_ss = tuple(np.atleast_2d(np.asarray(m, dtype=float))
                               for m in tf2ss(bb, aa))
        self._noise_gain = white_noise_scale(params.noise, b, a)

    def loop(self, speed_mps: float) -> ClosedLoopSystem:
        """The linearised loop at `speed_mps` (cached)."""
        return self._loop(speed_mps).system

    def _loop(self, speed_mps: float) -> _Loop:
        u = float(speed_mps)
        if not (np.isfinite(u) and u > 0.0):
            raise ConfigError(f'a path-error prediction needs a speed > 0, got {speed_mps!r}')
        if u in self._loops:
            return self._loops[u]
        sys = closed_loop_system(self._gains_for(u),
                                 loop_delay_steps=self.params.loop_delay_steps,
                                 vehicle=self.vehicle, nms_coupling=self.nms_coupling,
                                 noise_entry=self.params.resolved_noise_entry)
        stable = float(np.max(np.abs(np.linalg.eigvals(sys.A)))) < UNSTABLE_RADIUS
        std, solve = math.inf, _unstable_solve
        if stable:
            from scipy.linalg import lu_factor, lu_solve
            lu = lu_factor(np.eye(sys.A.shape[0]) - sys.A)
            def solve(rhs: FloatArray, lu: tuple[FloatArray, FloatArray] = lu) -> FloatArray:
                return np.asarray(lu_solve(lu, rhs))
            std = self._std(sys)
        self._loops[u] = _Loop(sys, stable, std, solve)
        return self._loops[u]

    def _std(self, sys: ClosedLoopSystem) -> float:
        if self._noise_gain == 0.0:
            return 0.0
        An, Bn, Cn, Dn = self._noise_ss
        n, m = sys.A.shape[0], An.shape[0]
        F = np.zeros((n + m, n + m))
        F[:n, :n] = sys.A
        G = np.zeros(n + m)
        if m:
            F[:n, n:] = np.outer(sys.b_noise, Cn[0])
            F[n:, n:] = An
            G[n:] = Bn[:, 0]
        G[:n] = sys.b_noise * float(Dn[0, 0])
        G *= self._noise_gain
        lyapunov = importlib.import_module('scipy.linalg').solve_discrete_lyapunov
        P = lyapunov(F, np.outer(G, G))
        return float(np.sqrt(max(P[sys.i_y, sys.i_y], 0.0)))

    def steady_state(self, speed_mps: float, curvature_1pm: float) -> PathErrorPrediction:
        """The path error at `speed_mps` on a constant `curvature_1pm` (an arc or straight).

        Parameters
        ----------
        speed_mps : float
            U [m/s], > 0.
        curvature_1pm : float
            kappa [1/m], positive left.

        Returns
        -------
        PathErrorPrediction
            Mean, standard deviation and Gamma (infinite mean/std when unstable).
        """
        k = float(curvature_1pm)
        if not np.isfinite(k):
            raise ConfigError(f'curvature_1pm must be finite, got {curvature_1pm!r}')
        lp = self._loop(speed_mps)
        u = float(speed_mps)
        gamma = u * u * abs(k)
        if not lp.stable:
            return PathErrorPrediction(u, k, math.inf, math.inf, gamma, False)
        T, n_p = self.params.driver.sample_period_s, self.params.driver.preview_points
        r = 0.5 * k * (u * T * np.arange(n_p + 1)) ** 2
        z = lp.solve(lp.system.B_road @ r + lp.system.b_curvature * k)
        return PathErrorPrediction(u, k, float(z[lp.system.i_y]), lp.std_m, gamma, True)

    def percentile_grid(self, speeds_mps: npt.ArrayLike, curvature_1pm: float,
                        percentile: float = 95.0) -> FloatArray:
        """Steady-state ``rho_lambda(|y_p0|)`` at each of `speeds_mps` on one curvature.

        Returns
        -------
        ndarray
            [m], inf where the loop is unstable.
        """
        preds = [self.steady_state(u, curvature_1pm) for u in np.asarray(speeds_mps).ravel()]
        return folded_normal_percentile(np.array([p.mean_m for p in preds]),
                                        np.array([p.std_m for p in preds]), percentile)

    def along_road(self, road: Road, speed_mps: float, s_from_m: float, s_to_m: float, *,
                   settle_s: float | None = None) -> RoadPathError:
        """The mean lateral error through a stretch of road at `speed_mps` (transitions too).

        The noise-free linear loop is started at rest (on the spine, aligned)
        `settle_s` before `s_from_m` and stepped with the road's preview offsets and
        curvature; the instants from `s_from_m` to `s_to_m` are returned.

        Parameters
        ----------
        road : Road
            The road.
        speed_mps : float
            U [m/s].
        s_from_m, s_to_m : float
            The stretch [m].
        settle_s : float, optional
            Lead-in [s] (default: the preview time plus 4 s, so the start has settled).

        Returns
        -------
        RoadPathError
            Means per instant and the stationary std.
        """
        lp = self._loop(speed_mps)
        u, T = float(speed_mps), self.params.driver.sample_period_s
        lead = (self.params.driver.preview_time_s + 4.0) if settle_s is None else settle_s
        s0 = max(float(road.s_m[0]), float(s_from_m) - u * lead)
        n = int(np.ceil((float(s_to_m) - s0) / (u * T))) + 1
        s = np.asarray(s0 + u * T * np.arange(n), dtype=np.float64)
        if s[-1] + u * self.params.driver.preview_time_s > float(road.s_m[-1]):
            raise ConfigError(f'the road ends at S={road.s_m[-1]:.0f} m, before the '
                              f'preview of {s_to_m:.0f} m at {u} m/s; give a shorter '
                              'stretch')
        keep = s >= s_from_m
        if not lp.stable:
            return RoadPathError(s[keep], np.full(int(keep.sum()), math.inf), math.inf, False)
        sys = lp.system
        r = preview_road_offsets(road, s, u, T, self.params.driver.preview_points)
        psi = road.heading_at(np.append(s, s[-1] + u * T))
        kappa = np.diff(psi) / (u * T)
        forcing = r @ sys.B_road.T + np.outer(kappa, sys.b_curvature)
        z = np.zeros(sys.A.shape[0])
        y = np.empty(n)
        for k in range(n):
            y[k] = z[sys.i_y]
            z = sys.A @ z + forcing[k]
        return RoadPathError(s[keep], y[keep], lp.std_m, True)


def _unstable_solve(rhs: FloatArray) -> FloatArray:
    return np.full(rhs.shape, math.inf)
