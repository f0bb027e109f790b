# SPDX-License-Identifier: Apache-2.0
"""Options and result of one driver identification, Odhams (2006) section 4.1.4.

Both are frozen, picklable dataclasses so fits can be farmed out to processes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from driver_sim.errors import ConfigError
from driver_sim.identification.diagnostics import ResidualDiagnostics
from driver_sim.identification.noise_model import (
    DEFAULT_ORDER_GRID,
    NOISE_ESTIMATORS,
    NoiseModel,
)
from driver_sim.identification.prediction import LQR_SOLVERS, NMS_STATE_SOURCES

__all__ = [
    'DEFAULT_INITIAL',
    'FIT_FLAGS',
    'NOISE_MODEL_KINDS',
    'PARAMETER_BOUNDS',
    'FitOptions',
    'FitResult',
]

#: Search box of every identifiable parameter (natural units). q_y, q_theta span the
#: thesis's domain (Fig. 4.14: [0, 0.1] x [0, 10]) with decades to spare; nms_freq_hz is
#: the feasible 0-9 Hz of section 5.2 (9 Hz is the fixed lead of N(s)).
PARAMETER_BOUNDS: dict[str, tuple[float, float]] = {
    'q_y': (1e-4, 1e3),
    'q_theta': (1e-4, 1e3),
    'nms_freq_hz': (0.05, 9.0),
    'nms_damping': (0.05, 3.0),
}

#: Starting point of the search: inside the thesis domain, away from the validation truth.
DEFAULT_INITIAL: dict[str, float] = {
    'q_y': 0.02, 'q_theta': 2.0, 'nms_freq_hz': 1.5, 'nms_damping': 0.6}

NOISE_MODEL_KINDS = ('arma', 'white', 'fixed')

#: Flags a FitResult can carry; any of them makes the fit doubtful (and warned).
FIT_FLAGS = {
    'at_bound': 'a parameter ended on its search bound',
    'not_converged': 'the noise/model iteration or the simplex search did not converge',
    'xi_upsilon_over_25deg': 'Xi(upsilon) > 25 deg, which the thesis treats as not '
                             'converged (section 5.2.1)',
    'noise_model_failed': 'a noise-model fit failed; the previous noise model was kept',
}


@dataclass(frozen=True, slots=True)
class FitOptions:
    """How `fit_driver_model` searches.

    Attributes
    ----------
    noise_model : {'arma', 'white'}
        ``'arma'``: iterate model selection and noise fitting (Figure 4.4);
        ``'white'``: ``H' = 1`` throughout (one optimisation, biased on coloured noise,
        section 4.2.1.2); ``'fixed'``: `fixed_noise_model` throughout (the "perfect"
        noise model ``H' = M`` of sections 4.2.1-4.2.5).
    fixed_noise_model : NoiseModel or None
        The H' of ``noise_model='fixed'``.
    noise_order : (int, int) or {'aic', 'bic'}
        ``(nc, na)`` of ``H' = C/A`` (the thesis's [2/2], [4/4], [5/5]) or an information
        criterion over `order_grid`, re-chosen at each noise fit.
    order_grid : tuple of (int, int)
        Candidates for an information-criterion choice.
    noise_estimator : str
        ``noise_model.NOISE_ESTIMATORS``; see that module for the choice.
    max_iterations : int
        Most optimisations, the first with ``H' = 1`` (thesis: 8 in ch. 4, 10 in ch. 5).
    param_rtol : float
        Converged when no parameter moves by more than this fraction between iterations.
    nms_states : {'measured', 'true'}
        Source of the G_VI-G_VIII NMS states (``prediction`` module docstring).
    initial : dict
        Start values (natural units) of the identified parameters.
    bounds : dict
        ``name -> (low, high)``; the search runs in log10 of each parameter.
    initial_step_dex, refine_step_dex : float
        Simplex size [decades] of the first optimisation and of the later, warm-started
        ones.
    xatol_dex : float
        Nelder-Mead ``xatol`` [decades].
    fatol_rel : float
        Nelder-Mead ``fatol`` relative to the cost at the start of each optimisation.
    max_evals : int
        Nelder-Mead ``maxfev`` per optimisation.
    warmup_s : float
        Samples after the largest delay left out of the cost (NMS start-up) [s].
    noise_warmup_s : float
        Samples of eps left out while 1/C(q) settles [s].
    max_root_radius : float
        Largest root modulus allowed in C(q).
    standard_errors : bool
        Compute Gauss-Newton standard errors (2 p extra evaluations).
    ljung_box_lags : int
        Lags of the Ljung-Box whiteness test of eps.
    bound_margin_dex : float
        A parameter within this many decades of a bound is flagged ``at_bound``.
    xi_upsilon_limit_deg : float
        Flag ``xi_upsilon_over_25deg`` above this Xi(upsilon) (thesis: 25 deg).
    solver : {'structured', 'dense'}
        Preview-LQR solver of the core (``core.lqr_preview``).
    reuse_products : bool
        Precompute the regressors once per data (False: the naive reference path).
    """

    noise_model: str = 'arma'
    fixed_noise_model: NoiseModel | None = None
    noise_order: tuple[int, int] | str = (2, 2)
    order_grid: tuple[tuple[int, int], ...] = DEFAULT_ORDER_GRID
    noise_estimator: str = 'hr_pem'
    max_iterations: int = 10
    param_rtol: float = 5e-3
    nms_states: str = 'measured'
    initial: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_INITIAL))
    bounds: dict[str, tuple[float, float]] = field(
        default_factory=lambda: dict(PARAMETER_BOUNDS))
    initial_step_dex: float = 0.3
    refine_step_dex: float = 0.05
    xatol_dex: float = 1e-3
    fatol_rel: float = 1e-7
    max_evals: int = 2000
    warmup_s: float = 1.0
    noise_warmup_s: float = 2.0
    max_root_radius: float = 0.99
    standard_errors: bool = True
    ljung_box_lags: int = 20
    bound_margin_dex: float = 1e-3
    xi_upsilon_limit_deg: float = 25.0
    solver: str = 'structured'
    reuse_products: bool = True

    def __post_init__(self) -> None:
        if self.noise_model not in NOISE_MODEL_KINDS:
            raise ConfigError(f'unknown noise_model {self.noise_model!r}; valid: '
                              f'{", ".join(NOISE_MODEL_KINDS)}')
        if (self.noise_model == 'fixed') != (self.fixed_noise_model is not None):
            raise ConfigError("give fixed_noise_model exactly when noise_model='fixed' "
                              f'(got noise_model={self.noise_model!r})')
        order = self.noise_order
        if isinstance(order, str):
            if order not in ('aic', 'bic'):
                raise ConfigError(f"noise_order must be (nc, na) or 'aic'/'bic', got "
                                  f'{order!r}')
        else:
            pair = tuple(order)
            if (len(pair) != 2 or not all(isinstance(v, (int, np.integer)) for v in pair)
                    or min(pair) < 0):
                raise ConfigError(f'noise_order must be two integers (nc, na) >= 0, got '
                                  f'{self.noise_order!r}; e.g. (2, 2) for [2/2]')
            object.__setattr__(self, 'noise_order', (int(pair[0]), int(pair[1])))
        if self.noise_estimator not in NOISE_ESTIMATORS:
            raise ConfigError(f'unknown noise_estimator {self.noise_estimator!r}; valid: '
                              f'{", ".join(NOISE_ESTIMATORS)}')
        if self.nms_states not in NMS_STATE_SOURCES:
            raise ConfigError(f'unknown nms_states {self.nms_states!r}; valid: '
                              f'{", ".join(NMS_STATE_SOURCES)}')
        if self.solver not in LQR_SOLVERS:
            raise ConfigError(f'unknown solver {self.solver!r}; valid: '
                              f'{", ".join(LQR_SOLVERS)}')
        if not (isinstance(self.max_iterations, (int, np.integer)) and self.max_iterations >= 1):
            raise ConfigError(f'max_iterations must be an integer >= 1, got '
                              f'{self.max_iterations!r}')
        for name in ('param_rtol', 'initial_step_dex', 'refine_step_dex', 'xatol_dex',
                     'fatol_rel'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f'{name} must be > 0, got {v!r}')
        for name in ('warmup_s', 'noise_warmup_s', 'bound_margin_dex'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ConfigError(f'{name} must be >= 0, got {v!r}')
        bounds = dict(PARAMETER_BOUNDS)
        bounds.update(self.bounds)
        for name, (lo, hi) in bounds.items():
            if not (0.0 < lo < hi < np.inf):
                raise ConfigError(f'bounds[{name!r}] must satisfy 0 < low < high, got '
                                  f'({lo!r}, {hi!r})')
        object.__setattr__(self, 'bounds', bounds)
        initial = dict(DEFAULT_INITIAL)
        initial.update(self.initial)
        for name, v in initial.items():
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f'initial[{name!r}] must be > 0, got {v!r}')
        object.__setattr__(self, 'initial', initial)


@dataclass(frozen=True, slots=True)
class FitResult:
    """One identification (failure is data: check `flags` before trusting it).

    Attributes
    ----------
    model : str
        ``'G_I'`` ... ``'G_VIII'``.
    parameters : dict
        Identified values, natural units (``q_y`` [1/m^2], ``q_theta`` [1/rad^2],
        ``nms_freq_hz`` [Hz], ``nms_damping`` [-]).
    fixed : dict
        Values held fixed that define the model (NMS values, N_d), for traceability.
    delay_s : float
        tau' used (fixed, or chosen by the shift search of eq. 4.17) [s].
    noise_model : NoiseModel
        The H' of the last optimisation.
    xi_upsilon_deg, xi_eps_deg : float
        RMS of upsilon and eps over the cost window [deg].
    vaf_percent : float
        ``100 (1 - var(upsilon) / var(delta))`` over the window.
    ljung_box_pvalue : float
        Ljung-Box p-value of eps (whiteness; small values reject white eps).
    iterations : int
        Optimisations run (the first with H' = 1).
    converged : bool
        The parameters moved less than ``param_rtol`` in the last iteration and the last
        simplex search converged.
    n_evals : int
        Cost evaluations, standard errors included.
    wall_time_s : float
        Elapsed time of the fit [s].
    standard_errors : dict
        Gauss-Newton standard errors, natural units: ``cov = s^2 (J'J)^-1`` with J the
        central-difference Jacobian of eps with respect to log10 of the parameters at the
        optimum (H' and tau' held), ``s^2 = sum(eps^2) / (N - p)``, mapped by
        ``d theta = ln(10) theta d log10(theta)``. They ignore the closed-loop
        correlation of noise and input, so treat them as a lower bound; NaN when J'J is
        singular.
    covariance : dict
        The whole ``s^2 (J'J)^-1`` in natural units (name -> name -> value; the square roots
        of its diagonal are `standard_errors`): the q_y-q_theta correlation is in it
        (`correlation`).
    diagnostics : ResidualDiagnostics or None
        Whiteness of eps and its independence of the inputs
        (`identification.diagnostics`); None with fewer than three samples.
    flags : tuple of str
        Keys of ``FIT_FLAGS``; empty for a clean fit.
    message : str
        One line on how the fit ended.
    n_samples : int
        Samples in the cost window.
    speed_mps : float
        U of the data [m/s].
    delay_candidates_s : tuple of float
        The tau' considered.
    history : tuple of dict
        Parameter values after each optimisation (Figure 5.1).
    """

    model: str
    parameters: dict[str, float]
    fixed: dict[str, float]
    delay_s: float
    noise_model: NoiseModel
    xi_upsilon_deg: float
    xi_eps_deg: float
    vaf_percent: float
    ljung_box_pvalue: float
    iterations: int
    converged: bool
    n_evals: int
    wall_time_s: float
    standard_errors: dict[str, float]
    flags: tuple[str, ...]
    message: str
    n_samples: int
    speed_mps: float
    delay_candidates_s: tuple[float, ...]
    history: tuple[dict[str, float], ...]
    covariance: dict[str, dict[str, float]] = field(default_factory=dict)
    diagnostics: ResidualDiagnostics | None = None

    @property
    def ok(self) -> bool:
        """True when no flag is set."""
        return not self.flags

    @property
    def correlation(self) -> dict[str, dict[str, float]]:
        """The parameter correlation matrix of `covariance` (NaN where it is undefined)."""
        sd = {k: math.sqrt(v[k]) if v[k] > 0 else math.nan
              for k, v in self.covariance.items()}
        return {a: {b: c / (sd[a] * sd[b]) for b, c in row.items()}
                for a, row in self.covariance.items()}
