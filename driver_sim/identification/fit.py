# SPDX-License-Identifier: Apache-2.0
"""Direct prediction-error identification of a driver model, Odhams (2006) 4.1.4, 5.1.3.

The procedure of Figure 4.4:

1. optimum model selection (eqs. 4.15, 4.20): Nelder-Mead (``scipy.optimize.minimize``,
   the thesis's ``fminsearch``) over log10 of the model's identified parameters
   (``DRIVER_MODELS[name].identified``) minimises ``Xi(eps)``, the RMS of
   ``eps = H'^-1 (delta - delta')`` (eq. 4.12) over a window common to all evaluations;
   ``H'_0 = 1``;
2. noise model identification (eqs. 4.18, 4.19, 4.21): an ARMA ``H' = C/A`` is fitted to
   ``upsilon = delta - delta'`` at the optimum (``noise_model``);
3. repeat 1-2, each search warm-started from the last optimum, until no parameter moves
   by more than ``param_rtol`` or ``max_iterations`` optimisations have run. A fit may
   itself start from another fit's optimum and H' (``warm_start``; a chained delay
   sweep).

The delay tau' is whole steps of T, either fixed, or chosen by shifting delta' for every
evaluated point over a set of candidates (eqs. 4.16, 4.17; one extra filter pass per
candidate, no extra LQR solve), or swept by `fit_delay_sweep` (the delay study of section
5.2). The window starts after the largest candidate delay plus ``warmup_s``, and eps is
scored after a further ``noise_warmup_s``, so every evaluation and every candidate delay
is scored on the same samples.

The functions are pure: data and options in, a frozen `FitResult` out, no state kept
between calls (fits can run in parallel processes).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize

from driver_sim.core.driver_model import DriverParams, get_driver_model
from driver_sim.core.lqr_driver import whole_steps
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError, DriverSimWarning, IdentificationError, ModelError
from driver_sim.identification.data import IdentificationData
from driver_sim.identification.diagnostics import (
    prediction_scores,
    residual_diagnostics,
    window_inputs,
)
from driver_sim.identification.noise_model import (
    WHITE_NOISE_MODEL,
    NoiseModel,
    fit_noise_model,
    select_noise_model,
)
from driver_sim.identification.prediction import Predictor
from driver_sim.identification.results import FIT_FLAGS, FitOptions, FitResult

__all__ = ['MIN_FIT_SAMPLES', 'fit_delay_sweep', 'fit_driver_model']

FloatArray = npt.NDArray[np.float64]

#: Fewest samples in the cost window (10 s at 0.05 s).
MIN_FIT_SAMPLES = 200


class _Objective:
    """Cost of one parameter vector (log10 space) with a given noise model."""

    def __init__(self, predictor: Predictor, names: tuple[str, ...], noise_skip: int) -> None:
        self.predictor, self.names, self.noise_skip = predictor, names, noise_skip
        self.noise: NoiseModel = WHITE_NOISE_MODEL
        self.n_evals = 0
        self.n_failed = 0

    def params(self, z: FloatArray) -> DriverParams:
        return self.predictor.driver_params(
            {name: float(10.0 ** v) for name, v in zip(self.names, z, strict=True)})

    def upsilon(self, z: FloatArray) -> FloatArray:
        """(n_delays, n_window) prediction errors."""
        return self.predictor.target[None, :] - self.predictor.predictions(self.params(z))

    def errors(self, z: FloatArray) -> tuple[FloatArray | None, FloatArray]:
        """upsilon (None where the LQR fails) and Xi(eps) [rad] for every delay candidate."""
        self.n_evals += 1
        try:
            ups = self.upsilon(z)
        except ModelError:
            self.n_failed += 1
            return None, np.full(len(self.predictor.shifts), np.inf)
        eps = self.noise.whiten(ups, axis=1)[:, self.noise_skip:]
        with np.errstate(over='ignore', invalid='ignore'):
            c = np.sqrt(np.mean(eps * eps, axis=1))
        return ups, np.where(np.isfinite(c), c, np.inf)

    def costs(self, z: FloatArray) -> FloatArray:
        """Xi(eps) [rad] for every delay candidate (inf where the LQR fails)."""
        return self.errors(z)[1]

    def __call__(self, z: FloatArray) -> float:
        return float(np.min(self.costs(z)))


def _simplex(z: FloatArray, step: float, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """A right-angled simplex at z, stepping inwards at the bounds."""
    pts = [z]
    for i in range(z.shape[0]):
        p = z.copy()
        p[i] = z[i] + step if z[i] + step <= hi[i] else z[i] - step
        pts.append(np.clip(p, lo, hi))
    return np.array(pts)


def _ljung_box_pvalue(eps: FloatArray, lags: int, model_df: int) -> float:
    from statsmodels.stats.diagnostic import acorr_ljungbox
    lag = max(int(lags), model_df + 5)
    if eps.shape[0] <= lag + 1:
        return float('nan')
    table = acorr_ljungbox(eps, lags=[lag], model_df=model_df)
    return float(np.asarray(table['lb_pvalue'])[0])


def _covariance(obj: _Objective, z: FloatArray, j: int, h: float = 1e-3) -> FloatArray:
    """Gauss-Newton parameter covariance in natural units (see FitResult.covariance)."""
    def eps_of(zz: FloatArray) -> FloatArray:
        obj.n_evals += 1
        return obj.noise.whiten(obj.upsilon(zz)[j])[obj.noise_skip:]
    e0 = eps_of(z)
    J = np.empty((e0.shape[0], z.shape[0]))
    for i in range(z.shape[0]):
        dz = np.zeros_like(z)
        dz[i] = h
        try:
            J[:, i] = (eps_of(z + dz) - eps_of(z - dz)) / (2.0 * h)
        except ModelError:
            return np.full((z.shape[0], z.shape[0]), np.nan)
    dof = max(e0.shape[0] - z.shape[0], 1)
    s2 = float(e0 @ e0) / dof
    try:
        cov = s2 * np.linalg.inv(J.T @ J)       # of log10(theta)
    except np.linalg.LinAlgError:
        return np.full((z.shape[0], z.shape[0]), np.nan)
    d = np.log(10.0) * (10.0 ** z)              # d theta = ln(10) theta d log10(theta)
    return np.asarray(cov * np.outer(d, d))


def _fit_noise(ups: FloatArray, options: FitOptions, skip: int) -> NoiseModel:
    if isinstance(options.noise_order, str):
        return select_noise_model(ups, criterion=options.noise_order,
                                  orders=options.order_grid,
                                  estimator=options.noise_estimator, warmup=skip,
                                  max_root_radius=options.max_root_radius)
    return fit_noise_model(ups, options.noise_order, estimator=options.noise_estimator,
                           max_root_radius=options.max_root_radius, warmup=skip)


def _resolve_base(model: str, base: DriverParams | None) -> DriverParams:
    name = get_driver_model(model).name
    if base is None:
        return DriverParams(name)
    if base.model != name:
        raise ConfigError(f'base parameters are for {base.model} but the fit is of {name}; '
                          f'pass DriverParams({name!r}, ...) or leave base=None')
    return base


def fit_driver_model(data: IdentificationData, model: str, *, delay_s: float = 0.2,
                     delay_candidates_s: Sequence[float] | None = None,
                     window_delay_s: float | None = None,
                     options: FitOptions | None = None, base: DriverParams | None = None,
                     vehicle: VehicleParams = DEFAULT_VEHICLE,
                     warm_start: FitResult | None = None) -> FitResult:
    """Identify one driver model from one trial by the direct method.

    Parameters
    ----------
    data : IdentificationData
        The trial, at the model period.
    model : str
        ``'G_I'`` ... ``'G_VIII'``.
    delay_s : float, optional
        Fixed tau' [s], a whole number of T (ignored when `delay_candidates_s` is given).
    delay_candidates_s : sequence of float, optional
        Search tau' over these by shifting, for every evaluated point (eq. 4.17).
    window_delay_s : float, optional
        Start the cost window as if the largest delay were this [s], so fits at different
        delays score the same samples (`fit_delay_sweep` sets it).
    options : FitOptions, optional
        Search settings (defaults: [2/2] ARMA noise model, 10 iterations).
    base : DriverParams, optional
        Fixed values of the model (T, preview, N_d = 4, the NMS values not identified:
        G_V xi = 0.707, G_VII xi = 0.45, G_VIII omega_n = 1 Hz). Default
        ``DriverParams(model)``.
    vehicle : VehicleParams, optional
        The vehicle the driver is assumed to have learnt.
    warm_start : FitResult, optional
        A fit of the same model to the same data (at a neighbouring delay): the search
        starts from its estimate with its noise model H' and the refining step, instead of
        from ``options.initial`` with H' = 1 (`fit_delay_sweep` chains its delays so).

    Returns
    -------
    FitResult
        Estimates, diagnostics and flags. A doubtful result is flagged and a
        ``DriverSimWarning`` is emitted.

    Raises
    ------
    ConfigError
        On bad options, or a trial too short for the delay and start-up windows.
    IdentificationError
        If no evaluated parameter set gave a finite cost.
    """
    started = time.perf_counter()
    opts = options if options is not None else FitOptions()
    params0 = _resolve_base(model, base)
    mdl = get_driver_model(params0.model)
    names = mdl.identified
    T, n = data.sample_period_s, data.n_samples
    candidates = tuple(float(d) for d in (delay_candidates_s if delay_candidates_s is not None
                                          else (delay_s,)))
    if not candidates:
        raise ConfigError('delay_candidates_s is empty; give at least one delay')
    steps = [whole_steps(d, T, 'delay_s') for d in candidates]
    nd = int(params0.delay_states) if mdl.name == 'G_IV' else 0
    widest = max(steps) if window_delay_s is None else max(
        max(steps), whole_steps(window_delay_s, T, 'window_delay_s'))
    start = widest + nd + int(round(opts.warmup_s / T))
    skip = int(round(opts.noise_warmup_s / T))
    if n - start - skip < MIN_FIT_SAMPLES:
        raise ConfigError(
            f'the trial has {n} samples ({n * T:.1f} s) but the delay ({widest} steps), '
            f'the G_IV register ({nd}) and the start-up windows ({start - widest - nd} + '
            f'{skip}) leave {n - start - skip}; the fit needs at least {MIN_FIT_SAMPLES} '
            f'({MIN_FIT_SAMPLES * T:g} s): use a longer trial or shorter delay/warm-up')
    predictor = Predictor(data, params0, delay_steps=steps, start_index=start,
                          nms_states=opts.nms_states, vehicle=vehicle, solver=opts.solver,
                          reuse=opts.reuse_products)
    obj = _Objective(predictor, names, skip)
    if opts.fixed_noise_model is not None:
        obj.noise = opts.fixed_noise_model
    lo = np.log10([opts.bounds[nm][0] for nm in names])
    hi = np.log10([opts.bounds[nm][1] for nm in names])
    if warm_start is not None:
        if warm_start.model != mdl.name:
            raise ConfigError(f'warm_start is a {warm_start.model} fit, not {mdl.name}')
        start_values = warm_start.parameters
        if opts.noise_model == 'arma':
            obj.noise = warm_start.noise_model
    else:
        start_values = opts.initial
    z = np.clip(np.log10([start_values[nm] for nm in names]), lo, hi)
    history: list[dict[str, float]] = []
    flags: list[str] = []
    converged = nm_ok = False
    iterations = 0
    for it in range(opts.max_iterations):
        f0 = obj(z)
        if not np.isfinite(f0) and it == 0:
            f0 = 1.0
        step = opts.initial_step_dex if it == 0 and warm_start is None else opts.refine_step_dex
        with np.errstate(invalid='ignore'):     # inf costs where an LQR solve failed
            res = minimize(obj, z, method='Nelder-Mead',
                           bounds=list(zip(lo, hi, strict=True)),
                           options={'xatol': opts.xatol_dex, 'fatol': opts.fatol_rel * f0,
                                    'maxfev': opts.max_evals,
                                    'initial_simplex': _simplex(z, step, lo, hi)})
        iterations += 1
        if not np.isfinite(res.fun):
            raise IdentificationError(
                f'{mdl.name}: no evaluated parameter set gave a finite cost '
                f'({obj.n_failed} of {obj.n_evals} LQR solves failed); check the data '
                'and the bounds')
        z_new = np.asarray(res.x, dtype=float)
        nm_ok = bool(res.success)
        change = float(np.max(np.abs(10.0 ** (z_new - z) - 1.0)))
        z = z_new
        history.append({nm: float(10.0 ** v) for nm, v in zip(names, z, strict=True)})
        if opts.noise_model != 'arma':
            converged = nm_ok
            break
        if it > 0 and change < opts.param_rtol:
            converged = nm_ok
            break
        if it == opts.max_iterations - 1:
            break
        ups_all, costs = obj.errors(z)
        try:
            assert ups_all is not None                 # res.fun was finite at z
            obj.noise = _fit_noise(ups_all[int(np.argmin(costs))], opts, skip)
        except IdentificationError:
            if 'noise_model_failed' not in flags:
                flags.append('noise_model_failed')
    ups_all, costs = obj.errors(z)
    assert ups_all is not None
    j = int(np.argmin(costs))
    ups = ups_all[j]
    eps = obj.noise.whiten(ups)[skip:]
    ups_w = ups[skip:]
    target = predictor.target[skip:]
    cov = (_covariance(obj, z, j) if opts.standard_errors
           else np.full((len(names), len(names)), np.nan))
    se = np.sqrt(np.clip(np.diag(cov), 0.0, np.inf))
    se[~np.isfinite(np.diag(cov))] = np.nan
    start = predictor.start_index + skip          # eps[k] is data sample start + k
    diagnostics = residual_diagnostics(eps, window_inputs(
        data.preview_offsets_m[start:], data.lateral_velocity_mps[start:],
        data.yaw_rate_radps[start:])) if eps.size > 2 else None
    xi_ups, xi_eps, vaf = prediction_scores(target, ups_w, eps)
    margin = opts.bound_margin_dex
    if np.any(z <= lo + margin) or np.any(z >= hi - margin):
        flags.insert(0, 'at_bound')
    if not converged:
        flags.append('not_converged')
    if xi_ups > opts.xi_upsilon_limit_deg:
        flags.append('xi_upsilon_over_25deg')
    parameters = {nm: float(10.0 ** v) for nm, v in zip(names, z, strict=True)}
    fixed_params = predictor.driver_params(parameters)
    fixed: dict[str, float] = {}
    if mdl.has_nms:
        nms = fixed_params.nms
        fixed.update({k: float(getattr(nms, a)) for k, a in
                      (('nms_freq_hz', 'freq_hz'), ('nms_damping', 'damping'))
                      if k not in names})
    if mdl.name == 'G_IV':
        fixed['delay_states'] = float(nd)
    done = (f'converged after {iterations} iterations' if converged
            else f'stopped after {iterations} iterations without converging')
    message = f'{mdl.name}: {done} ({obj.n_evals} evaluations)'
    if flags:
        message += '; ' + '; '.join(FIT_FLAGS[f] for f in flags)
        warnings.warn(f'doubtful identification: {message}', DriverSimWarning, stacklevel=2)
    return FitResult(
        model=mdl.name, parameters=parameters, fixed=fixed, delay_s=candidates[j],
        noise_model=obj.noise, xi_upsilon_deg=xi_ups,
        xi_eps_deg=xi_eps, vaf_percent=vaf,
        ljung_box_pvalue=_ljung_box_pvalue(eps, opts.ljung_box_lags, sum(obj.noise.order)),
        iterations=iterations, converged=converged, n_evals=obj.n_evals,
        wall_time_s=time.perf_counter() - started,
        standard_errors={nm: float(v) for nm, v in zip(names, se, strict=True)},
        covariance={a: {b: float(cov[i, k]) for k, b in enumerate(names)}
                    for i, a in enumerate(names)},
        diagnostics=diagnostics,
        flags=tuple(flags), message=message, n_samples=int(eps.shape[0]),
        speed_mps=data.speed_mps, delay_candidates_s=candidates, history=tuple(history))


def fit_delay_sweep(data: IdentificationData, model: str, delays_s: Sequence[float], *,
                    options: FitOptions | None = None, base: DriverParams | None = None,
                    vehicle: VehicleParams = DEFAULT_VEHICLE,
                    chain: bool = True) -> tuple[FitResult, ...]:
    """Fit one model at each of a list of fixed delays (the study of section 5.2).

    All fits score the same samples (the window of the longest delay), so their
    ``xi_upsilon_deg`` are comparable (Figures 5.2, 5.4). Chained (the default), each
    delay's search starts from the previous delay's estimate and noise model H'
    (`fit_driver_model`'s `warm_start`), unless that estimate ended on a bound:
    neighbouring delays have neighbouring optima, so the sweep needs fewer evaluations.
    On the 8 bags x 7 models x 6 delays of a quick ``driver-sim study`` the chained sweeps
    took 13 % less time; 324 of the 336 fits ended within 1e-4 deg of the independent
    fits' Xi(eps), 8 lower and 4 higher; the parameters differed by 0.0002 dex (median)
    and 0.002 dex (90th percentile). ``bench/identify.py`` prints both timings.

    Parameters
    ----------
    data : IdentificationData
        The trial.
    model : str
        Driver model.
    delays_s : sequence of float
        tau' values [s], whole numbers of T (e.g. 0.05 ... 0.3).
    options, base, vehicle
        As `fit_driver_model`.
    chain : bool, optional
        Warm-start each delay from the one before it (False: every delay from
        ``options.initial`` with H' = 1, independently).

    Returns
    -------
    tuple of FitResult
        One per delay, in the order given.

    Raises
    ------
    ConfigError
        If `delays_s` is empty or a delay is not whole steps.
    """
    delays = tuple(float(d) for d in delays_s)
    if not delays:
        raise ConfigError('delays_s is empty; give at least one delay')
    widest = max(delays)
    fits: list[FitResult] = []
    for d in delays:
        # an estimate at a bound is a poor start: the simplex would hug the bound there
        warm = fits[-1] if chain and fits and 'at_bound' not in fits[-1].flags else None
        fits.append(fit_driver_model(data, model, delay_s=d, window_delay_s=widest,
                                     options=options, base=base, vehicle=vehicle,
                                     warm_start=warm))
    return tuple(fits)
