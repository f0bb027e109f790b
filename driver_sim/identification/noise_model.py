# SPDX-License-Identifier: Apache-2.0
"""Noise model H' = C(q)/A(q) of the prediction error, Odhams (2006) eqs. 4.12, 4.18-4.19.

The unweighted prediction error ``upsilon = delta - delta'`` estimates the driver noise
eta (eq. 4.11). An ARMA model ``A(q) upsilon = C(q) e`` is fitted to it and the weighted
error ``eps = H'^-1 upsilon = A(q)/C(q) upsilon`` (eq. 4.12) is what the fit minimises.
Orders are written as the thesis does, ``[nc/na]`` = [order of C / order of A].

Estimator (the thesis used MATLAB ``armax``, a prediction-error fit of A and C):

``'hr_pem'`` (default)
    statsmodels' Hannan-Rissanen estimate (``hannan_rissanen``, two-step, no bias
    correction: a long AR by Yule-Walker gives innovations, one least-squares regression
    gives A and C) as the start, refined by Gauss-Newton/Levenberg-Marquardt on the
    prediction-error criterion ``sum eps^2`` itself, with the analytic gradients
    ``d eps/d a_i = q^-i upsilon / C`` and ``d eps/d c_i = -q^-i eps / C`` (what ``armax``
    minimises). 5-10 ms for 2000-4000 samples.
``'hannan_rissanen'``
    The statsmodels start alone (about 2 ms). Good enough for [2/2] on M-coloured noise,
    but on the [4/4] noise ``N(q) M(q) e`` of G_VI-G_VIII (76 dB between 1 Hz and 10 Hz)
    its C is far off (Xi(eps) at the true driver 2.47e-3 rad against 1.60e-3 for the exact
    H'), which makes the fit run away to omega_n = 9 Hz; ``'hr_pem'`` reaches 1.60e-3.
``'hannan_rissanen_unbiased'``, ``'innovations_mle'``, ``'statespace'``
    The other statsmodels estimators, for checks: the MLEs agree with ``'hr_pem'`` but take
    0.2-0.7 s per fit (too slow for thousands of fits), the bias-corrected HR 12-15 ms
    (a Python loop in statsmodels) and it skips the correction when the first steps are
    not invertible.

statsmodels' parameters follow ``(1 - phi_1 L - ...) y = (1 + theta_1 L + ...) e``; here
``ar`` and ``ma`` are the coefficients of A(q) = 1 + a_1 q^-1 + ... and C(q) = 1 + c_1 q^-1
+ ... (``ar = [1, -phi]``, ``ma = [1, theta]``), as ``scipy.signal.lfilter`` takes them.

C must be minimum phase for 1/C to be stable. Roots of C outside the unit circle are
reflected inside (``z -> 1/conj(z)``, which keeps the shape of ``|C(e^jw)|``, the spectrum
the weighting uses) and any root beyond `max_root_radius` is pulled in to it; the number
moved is recorded in ``NoiseModel.adjusted_roots``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import signal

from driver_sim.errors import ConfigError, IdentificationError

__all__ = [
    'DEFAULT_ORDER_GRID',
    'NOISE_ESTIMATORS',
    'WHITE_NOISE_MODEL',
    'NoiseModel',
    'fit_noise_model',
    'select_noise_model',
]

FloatArray = npt.NDArray[np.float64]

NOISE_ESTIMATORS = ('hr_pem', 'hannan_rissanen', 'hannan_rissanen_unbiased',
                    'innovations_mle', 'statespace')
#: [nc/na] orders tried by an information-criterion choice (section 4.2.4, Fig. 4.13).
DEFAULT_ORDER_GRID = ((0, 1), (0, 2), (1, 2), (2, 2), (3, 3), (4, 4), (5, 5))
_CRITERIA = ('aic', 'bic')
#: Yule-Walker order of the first Hannan-Rissanen step (statsmodels' default is
#: log(n)^2, 68 for 4000 samples, 2-3x slower for no visible gain on these spectra).
_INITIAL_AR_ORDER = 30


@dataclass(frozen=True, slots=True)
class NoiseModel:
    """An ARMA noise model ``H'(q) = C(q)/A(q)``.

    Attributes
    ----------
    ar : tuple of float
        A(q) coefficients ``(1, a_1, ..., a_na)``.
    ma : tuple of float
        C(q) coefficients ``(1, c_1, ..., c_nc)``, minimum phase.
    sigma2 : float
        Variance of the white e [rad^2] (NaN for the fixed white model).
    estimator : str
        Which estimator produced it (``'none'`` for ``H' = 1``).
    adjusted_roots : int
        Roots of C reflected or pulled inside the unit circle.
    """

    ar: tuple[float, ...]
    ma: tuple[float, ...]
    sigma2: float
    estimator: str
    adjusted_roots: int = 0

    @property
    def order(self) -> tuple[int, int]:
        """``(nc, na)``, the thesis's [nc/na]."""
        return len(self.ma) - 1, len(self.ar) - 1

    @property
    def is_white(self) -> bool:
        """True for ``H' = 1``."""
        return self.order == (0, 0)

    @classmethod
    def from_filter(cls, b: npt.ArrayLike, a: npt.ArrayLike, *,
                    max_root_radius: float = 0.99) -> NoiseModel:
        """A given ``H'(q) = b(q)/a(q)``, e.g. the "perfect" ``H' = M`` of section 4.2.1.2.

        Parameters
        ----------
        b, a : array_like
            ``lfilter`` coefficients of H' (``core.noise.noise_filter`` gives M).
        max_root_radius : float, optional
            As `fit_noise_model`.

        Returns
        -------
        NoiseModel
            Normalised to ``A(0) = C(0) = 1`` (the gain of H' does not change eps's
            minimiser), C made minimum phase.

        Raises
        ------
        ConfigError
            If a leading coefficient is zero or a value is not finite.
        """
        bb, aa = np.atleast_1d(np.asarray(b, float)), np.atleast_1d(np.asarray(a, float))
        if not (np.all(np.isfinite(bb)) and np.all(np.isfinite(aa)) and bb[0] != 0.0
                and aa[0] != 0.0):
            raise ConfigError(f'H\' = b/a needs finite coefficients and b[0], a[0] != 0, got '
                              f'b={bb.tolist()}, a={aa.tolist()}')
        ma, moved = _minimum_phase(bb / bb[0], max_root_radius)
        return cls(tuple(float(v) for v in aa / aa[0]), tuple(float(v) for v in ma),
                   float('nan'), 'given', moved)

    def whiten(self, upsilon: npt.ArrayLike, axis: int = -1) -> FloatArray:
        """``eps = A(q)/C(q) upsilon`` from rest (eq. 4.12)."""
        x = np.asarray(upsilon, dtype=float)
        if self.is_white:
            return x
        return np.asarray(signal.lfilter(self.ar, self.ma, x, axis=axis))


#: ``H' = 1``, the first iteration of Figure 4.4 and the white-noise-model option.
WHITE_NOISE_MODEL = NoiseModel((1.0,), (1.0,), float('nan'), 'none', 0)


def _minimum_phase(ma: FloatArray, max_root_radius: float) -> tuple[FloatArray, int]:
    if ma.shape[0] < 2:
        return ma, 0
    roots = np.roots(ma)
    r = np.abs(roots)
    moved = int(np.sum(r > max_root_radius))
    if moved == 0:
        return ma, 0
    outside = r > 1.0
    roots = np.where(outside, 1.0 / np.conj(roots), roots)
    r = np.abs(roots)
    roots = np.where(r > max_root_radius, roots * (max_root_radius / np.maximum(r, 1e-300)),
                     roots)
    return np.real(np.poly(roots)), moved


def _pem_refine(x: FloatArray, ar: FloatArray, ma: FloatArray, warmup: int,
                max_root_radius: float, max_iter: int = 30,
                ) -> tuple[FloatArray, FloatArray, float]:
    """Levenberg-Marquardt on ``mean(eps[warmup:]^2)``, ``eps = A/C x``, C kept stable."""
    na, nc = ar.shape[0] - 1, ma.shape[0] - 1
    n = x.shape[0]

    def residual(a: FloatArray, c: FloatArray) -> FloatArray:
        return np.asarray(signal.lfilter(a, c, x))

    eps = residual(ar, ma)
    cost = float(np.mean(eps[warmup:] ** 2))
    lam = 1e-3
    for _ in range(max_iter):
        w = signal.lfilter([1.0], ma, x)
        g = signal.lfilter([1.0], ma, eps)
        J = np.empty((n - warmup, na + nc))
        for i in range(1, na + 1):
            J[:, i - 1] = w[warmup - i:n - i]
        for i in range(1, nc + 1):
            J[:, na + i - 1] = -g[warmup - i:n - i]
        r = eps[warmup:]
        JtJ, Jtr = J.T @ J, J.T @ r
        improved = False
        for _ in range(8):
            try:
                step = np.linalg.solve(JtJ + lam * np.diag(np.diag(JtJ) + 1e-12), -Jtr)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            a_new = np.concatenate(([1.0], ar[1:] + step[:na]))
            c_new = np.concatenate(([1.0], ma[1:] + step[na:]))
            if nc and np.max(np.abs(np.roots(c_new))) > max_root_radius:
                lam *= 10.0
                continue
            eps_new = residual(a_new, c_new)
            cost_new = float(np.mean(eps_new[warmup:] ** 2))
            if np.isfinite(cost_new) and cost_new < cost:
                done = cost - cost_new < 1e-8 * cost
                ar, ma, eps, cost = a_new, c_new, eps_new, cost_new
                lam = max(lam / 10.0, 1e-9)
                improved = True
                break
            lam *= 10.0
        if not improved or done:
            break
    return ar, ma, cost


def _statsmodels_fit(x: FloatArray, nc: int, na: int, estimator: str,
                     ) -> tuple[FloatArray, FloatArray, float]:
    # statsmodels warns about non-stationary/non-invertible start values; the checks
    # below handle both, so the warnings would only be noise to a caller.
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        if estimator in ('hr_pem', 'hannan_rissanen', 'hannan_rissanen_unbiased'):
            from statsmodels.tsa.arima.estimators.hannan_rissanen import hannan_rissanen
            p, _ = hannan_rissanen(
                x, ar_order=na, ma_order=nc, demean=False,
                initial_ar_order=max(_INITIAL_AR_ORDER, 2 * max(na, nc)),
                unbiased=None if estimator == 'hannan_rissanen_unbiased' else False)
        elif estimator == 'innovations_mle':
            from statsmodels.tsa.arima.estimators.innovations import innovations_mle
            p, _ = innovations_mle(x, order=(na, 0, nc), demean=False)
        else:
            from statsmodels.tsa.arima.estimators.statespace import statespace
            p, _ = statespace(x, order=(na, 0, nc), include_constant=False)
    ar = np.concatenate(([1.0], -np.asarray(p.ar_params, dtype=float)))
    ma = np.concatenate(([1.0], np.asarray(p.ma_params, dtype=float)))
    return ar, ma, float(p.sigma2)


def fit_noise_model(upsilon: npt.ArrayLike, order: tuple[int, int], *,
                    estimator: str = 'hr_pem', max_root_radius: float = 0.99,
                    warmup: int = 40) -> NoiseModel:
    """Fit ``A(q) upsilon = C(q) e`` (eqs. 4.18, 4.19).

    Parameters
    ----------
    upsilon : (n,) array_like
        Prediction error [rad], free of start-up transients.
    order : (int, int)
        ``(nc, na)``, the thesis's [nc/na] (e.g. (2, 2); (0, 0) gives ``H' = 1``).
    estimator : str, optional
        One of ``NOISE_ESTIMATORS`` (module docstring).
    max_root_radius : float, optional
        Largest modulus allowed for a root of C, < 1.
    warmup : int, optional
        Leading samples of eps left out of the ``'hr_pem'`` criterion (1/C settling).

    Returns
    -------
    NoiseModel
        With C minimum phase.

    Raises
    ------
    ConfigError
        On a bad order or estimator, or too short a series.
    IdentificationError
        If statsmodels fails or returns non-finite coefficients.
    """
    nc, na = (int(v) for v in order)
    if nc < 0 or na < 0 or (nc, na) != tuple(order):
        raise ConfigError(f'noise model order must be two integers (nc, na) >= 0, got '
                          f'{order!r}; e.g. (2, 2) for the thesis [2/2]')
    if estimator not in NOISE_ESTIMATORS:
        raise ConfigError(f'unknown noise estimator {estimator!r}; valid: '
                          f'{", ".join(NOISE_ESTIMATORS)}')
    if not 0.0 < max_root_radius < 1.0:
        raise ConfigError(f'max_root_radius must be in (0, 1), got {max_root_radius!r}')
    x = np.asarray(upsilon, dtype=float)
    need = max(10 * (nc + na), 4 * _INITIAL_AR_ORDER)
    if x.ndim != 1 or x.shape[0] < need:
        raise ConfigError(f'a [{nc}/{na}] noise model needs at least {need} samples of '
                          f'upsilon, got shape {x.shape}')
    if nc == 0 and na == 0:
        return NoiseModel((1.0,), (1.0,), float(np.mean(x * x)), estimator, 0)
    try:
        ar, ma, sigma2 = _statsmodels_fit(x, nc, na, estimator)
    except (ValueError, np.linalg.LinAlgError) as err:
        raise IdentificationError(f'the [{nc}/{na}] noise model could not be fitted by '
                                  f'{estimator} ({err})') from err
    if not (np.all(np.isfinite(ar)) and np.all(np.isfinite(ma))):
        raise IdentificationError(f'{estimator} returned non-finite [{nc}/{na}] noise-model '
                                  'coefficients')
    ma, moved = _minimum_phase(ma, max_root_radius)
    if estimator == 'hr_pem':
        ar, ma, sigma2 = _pem_refine(x, ar, ma, min(int(warmup), x.shape[0] // 4),
                                     max_root_radius)
    return NoiseModel(tuple(float(v) for v in ar), tuple(float(v) for v in ma), sigma2,
                      estimator, moved)


def select_noise_model(upsilon: npt.ArrayLike, *, criterion: str = 'aic',
                       orders: Sequence[tuple[int, int]] = DEFAULT_ORDER_GRID,
                       estimator: str = 'hr_pem', warmup: int = 40,
                       max_root_radius: float = 0.99) -> NoiseModel:
    """Choose the noise-model order by an information criterion over a small grid.

    Each candidate is fitted by `fit_noise_model`; its score is
    ``n log(mean(eps^2)) + k (nc + na)`` on ``eps = A/C upsilon`` after `warmup` samples
    (k = 2 for AIC, log n for BIC), the Gaussian conditional likelihood up to a constant.

    Parameters
    ----------
    upsilon : (n,) array_like
        Prediction error [rad].
    criterion : {'aic', 'bic'}, optional
        The information criterion.
    orders : sequence of (nc, na), optional
        Candidates (default `DEFAULT_ORDER_GRID`).
    estimator : str, optional
        As `fit_noise_model`.
    warmup : int, optional
        Samples of eps left out while 1/C settles.
    max_root_radius : float, optional
        As `fit_noise_model`.

    Returns
    -------
    NoiseModel
        The candidate with the lowest score.

    Raises
    ------
    ConfigError
        On an unknown criterion or an empty grid.
    IdentificationError
        If no candidate could be fitted.
    """
    if criterion not in _CRITERIA:
        raise ConfigError(f'unknown criterion {criterion!r}; valid: {", ".join(_CRITERIA)}')
    if not orders:
        raise ConfigError('orders must list at least one (nc, na)')
    x = np.asarray(upsilon, dtype=float)
    n = x.shape[0] - warmup
    penalty = 2.0 if criterion == 'aic' else float(np.log(max(n, 2)))
    best: tuple[float, NoiseModel] | None = None
    errors = []
    for order in orders:
        try:
            model = fit_noise_model(x, order, estimator=estimator,
                                    max_root_radius=max_root_radius, warmup=warmup)
        except IdentificationError as err:
            errors.append(str(err))
            continue
        eps = model.whiten(x)[warmup:]
        score = n * float(np.log(np.mean(eps * eps))) + penalty * sum(model.order)
        if best is None or score < best[0]:
            best = (score, model)
    if best is None:
        raise IdentificationError('no noise-model order could be fitted: ' + '; '.join(errors))
    return best[1]
