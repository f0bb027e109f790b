# SPDX-License-Identifier: Apache-2.0
"""Validation of the identification on simulated drivers, Odhams (2006) 4.2.6, Table 4.2.

A known driver (truth {q_y, q_theta} = {0.05, 5}, omega_n = 1 Hz, the model's default xi)
drives fresh random roads (eq. 4.24: kappa = 5e-5, gamma = -2, chi_cut = 0.05 cycles/m,
100 s) with coloured noise M (eq. 4.23, Xi(eta) = 10 deg) and tau = 0.2 s; each run is
identified with tau' = tau and a fitted noise model ([2/2] for G_I-G_V, [4/4] for
G_VI-G_VIII, at most 8 iterations). Bias and spread follow eqs. 4.26, 4.27::

    mu_err    = 100 (mean(q') - q_G) / q_G          sigma_err = 100 std(q') / q_G

`TABLE_4_2` holds the thesis's rows (read from the table, which wins over the body text
where they differ, e.g. G_II and G_VII at 20 m/s). Every trial is a pure function of
(`ValidationSetup`, trial index) so trials can be mapped over processes: pass
``map_fn=executor.map``.

Simulation choices: ``nms_coupling='continuous'`` (the thesis's eq. 3.37), noise scaled to
exactly Xi(eta) over each run (``noise_scale='sample'``, as the thesis did), noise at the
model's default entry (after the NMS for G_V, at its input for G_VI-G_VIII). Unless told
otherwise the G_VI-G_VIII fits use the simulated driver's internal NMS states
(``nms_states='true'``), as chapter 4 could; ``'measured'`` is the chapter-5 variant.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.driver_model import DriverParams, get_driver_model
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.errors import ConfigError, IdentificationError
from driver_sim.identification.data import from_simulation
from driver_sim.identification.fit import fit_driver_model
from driver_sim.identification.results import FitOptions, FitResult

__all__ = [
    'TABLE_4_2',
    'ThesisRow',
    'TrialSpec',
    'ValidationResult',
    'ValidationSetup',
    'default_options',
    'run_validation_trial',
    'summarize_validation',
    'validate',
]


@dataclass(frozen=True, slots=True)
class ThesisRow:
    """One row of Table 4.2: percentages of the true values (eqs. 4.26, 4.27).

    Attributes
    ----------
    figure : str
        The figure the row belongs to.
    mu_err, sigma_err : dict
        Parameter name -> percentage.
    """

    figure: str
    mu_err: dict[str, float]
    sigma_err: dict[str, float]


def _row(figure: str, mu: tuple[float, ...], sigma: tuple[float, ...],
         names: tuple[str, ...] = ('q_y', 'q_theta')) -> ThesisRow:
    return ThesisRow(figure, dict(zip(names, mu, strict=True)),
                     dict(zip(names, sigma, strict=True)))


_W = ('q_y', 'q_theta', 'nms_freq_hz')
_X = ('q_y', 'q_theta', 'nms_damping')
_ALL = ('q_y', 'q_theta', 'nms_freq_hz', 'nms_damping')

#: Table 4.2 of the thesis, keyed by (model, speed in m/s).
TABLE_4_2: dict[tuple[str, float], ThesisRow] = {
    ('G_I', 20.0): _row('4.20', (-2.2, -4.6), (12.8, 33.8)),
    ('G_I', 50.0): _row('4.20', (-1.0, 0.4), (10.8, 32.1)),
    ('G_II', 20.0): _row('4.22', (0.0, 1.4), (11.4, 29.5)),
    ('G_III', 20.0): _row('4.24', (0.4, -1.0), (12.4, 31.9)),
    ('G_III', 50.0): _row('4.24', (-1.2, 5.4), (8.8, 25.8)),
    ('G_IV', 20.0): _row('4.26', (1.0, 6.1), (14.0, 36.7)),
    ('G_IV', 50.0): _row('4.26', (-1.2, -2.0), (11.8, 32.3)),
    ('G_V', 20.0): _row('4.28', (2.4, -6.2, 0.5), (10.6, 19.1, 5.8), _W),
    ('G_VI', 20.0): _row('4.30', (3.6, -4.7, -12.8, 17.1), (34.4, 89.5, 81.5, 89.6), _ALL),
    ('G_VI', 50.0): _row('4.31', (-9.4, -28.5, 1.0, 22.9), (30.8, 62.2, 41.8, 98.4), _ALL),
    ('G_VII', 20.0): _row('4.32', (-3.4, -15.4, -17.1), (14.8, 39.4, 24.2), _W),
    ('G_VII', 50.0): _row('4.33', (-3.6, 2.4, 1.8), (24.4, 31.3, 13.7), _W),
    ('G_VIII', 20.0): _row('4.34', (13.6, -3.1, 31.5), (34.2, 66.5, 135.6), _X),
    ('G_VIII', 50.0): _row('4.35', (3.0, 6.3, 3.8), (19.8, 45.4, 23.6), _X),
}


@dataclass(frozen=True, slots=True)
class ValidationSetup:
    """The simulated experiment and the identification settings (Table 4.2 caption).

    Attributes
    ----------
    model : str
        Driver model, both simulated and identified.
    speed_mps : float
        U [m/s].
    seed : int
        Root seed; trial i uses ``SeedSequence(seed, spawn_key=(i,))``.
    truth : dict
        ``q_y``, ``q_theta`` (and NMS values) of the simulated driver.
    delay_s : float
        tau = tau' [s].
    noise_rms_rad : float
        Xi(eta) [rad] (10 deg).
    noise_colour : str
        ``'M'`` or ``'white'``.
    duration_s : float
        Track duration [s] (100).
    skip_s : float
        Leading seconds left out of the data (0: the thesis used whole runs).
    road : RandomRoadParams
        Road spectrum (chi_cut = 0.05 cycles/m, kappa = 5e-5, gamma = -2).
    nms_coupling : str
        ``simulate_closed_loop`` NMS coupling.
    options : FitOptions
        Identification settings.
    """

    model: str
    speed_mps: float
    seed: int = 0
    truth: dict[str, float] = field(default_factory=dict)
    delay_s: float = 0.2
    noise_rms_rad: float = float(np.deg2rad(10.0))
    noise_colour: str = 'M'
    duration_s: float = 100.0
    skip_s: float = 0.0
    road: RandomRoadParams = field(
        default_factory=lambda: RandomRoadParams(cutoff_cycles_per_m=0.05))
    nms_coupling: str = 'continuous'
    options: FitOptions = field(default_factory=FitOptions)

    def __post_init__(self) -> None:
        mdl = get_driver_model(self.model)
        object.__setattr__(self, 'model', mdl.name)
        truth = {'q_y': 0.05, 'q_theta': 5.0}
        if mdl.has_nms:
            truth['nms_freq_hz'] = 1.0
            truth['nms_damping'] = mdl.default_nms_damping
        unknown = set(self.truth) - set(truth)
        if unknown:
            raise ConfigError(f'truth has unknown names {sorted(unknown)}; {mdl.name} takes '
                              f'{", ".join(truth)}')
        truth.update(self.truth)
        object.__setattr__(self, 'truth', truth)
        if not (np.isfinite(self.speed_mps) and self.speed_mps > 0.0):
            raise ConfigError(f'speed_mps must be > 0, got {self.speed_mps!r}')
        if not (np.isfinite(self.duration_s) and self.duration_s > self.skip_s >= 0.0):
            raise ConfigError(f'need duration_s > skip_s >= 0, got {self.duration_s!r}, '
                              f'{self.skip_s!r}')

    @property
    def driver(self) -> DriverParams:
        """The simulated driver."""
        t = self.truth
        return DriverParams(self.model, q_y=t['q_y'], q_theta=t['q_theta'],
                            nms_freq_hz=t.get('nms_freq_hz', 1.0),
                            nms_damping=t.get('nms_damping'))


@dataclass(frozen=True, slots=True)
class TrialSpec:
    """One validation trial (picklable, for ``map_fn``).

    Attributes
    ----------
    setup : ValidationSetup
        The experiment.
    index : int
        Trial number; seeds the road and noise with ``SeedSequence(seed, (index,))``.
    """

    setup: ValidationSetup
    index: int


def run_validation_trial(spec: TrialSpec) -> FitResult:
    """Simulate one run on a fresh road and identify it.

    Parameters
    ----------
    spec : TrialSpec
        Setup and trial index; the same spec gives the same result.

    Returns
    -------
    FitResult
        The identification of that run.

    Raises
    ------
    ConfigError
        If the simulation diverges (e.g. G_II at 50 m/s, section 4.2.6.2).
    """
    s = spec.setup
    rng = np.random.default_rng(np.random.SeedSequence(s.seed, spawn_key=(spec.index,)))
    driver = s.driver
    T = driver.sample_period_s
    length = s.speed_mps * (s.duration_s + driver.preview_time_s) + 20.0 * s.speed_mps * T
    road = random_road(length, s.road, rng=rng)
    vp = VirtualDriverParams(driver=driver, loop_delay_s=s.delay_s,
                             noise=NoiseParams(rms_rad=s.noise_rms_rad, colour=s.noise_colour))
    sim = simulate_closed_loop(road, vp, speed_mps=s.speed_mps, duration_s=s.duration_s,
                               rng=rng, nms_coupling=s.nms_coupling, noise_scale='sample')
    data = from_simulation(sim, skip_s=s.skip_s, nms=driver.nms if driver.has_nms else None,
                           metadata={'trial': spec.index, 'seed': s.seed})
    base = DriverParams(s.model, nms_freq_hz=driver.nms_freq_hz,
                        nms_damping=driver.nms_damping)
    return fit_driver_model(data, s.model, delay_s=s.delay_s, options=s.options, base=base)


@dataclass(frozen=True, slots=True)
class ValidationResult:
    """Bias and spread of repeated identifications against the truth.

    Attributes
    ----------
    setup : ValidationSetup
        What was simulated and how it was fitted.
    trials : int
        Number of fits.
    mean, std : dict
        Mean and standard deviation (ddof = 1) of each identified parameter.
    mu_err, sigma_err : dict
        Eqs. 4.26, 4.27 [%].
    mu_err_se : dict
        Standard error of mu_err, ``sigma_err / sqrt(trials)`` [%]; a bias is
        significant when ``|mu_err| > 2 mu_err_se``.
    median_se : dict
        Median Gauss-Newton standard error of the fits, as a percentage of the truth
        (compare with sigma_err).
    thesis : ThesisRow or None
        The Table 4.2 row for (model, speed), if any.
    n_flagged : int
        Fits with any flag.
    flag_counts : dict
        Flag -> number of fits carrying it.
    median_wall_time_s : float
        Median fit time [s].
    fits : tuple of FitResult
        Every fit, in trial order.
    """

    setup: ValidationSetup
    trials: int
    mean: dict[str, float]
    std: dict[str, float]
    mu_err: dict[str, float]
    sigma_err: dict[str, float]
    mu_err_se: dict[str, float]
    median_se: dict[str, float]
    thesis: ThesisRow | None
    n_flagged: int
    flag_counts: dict[str, int]
    median_wall_time_s: float
    fits: tuple[FitResult, ...]


def summarize_validation(setup: ValidationSetup, fits: Iterable[FitResult],
                         ) -> ValidationResult:
    """Eqs. 4.26, 4.27 over a set of fits of one setup.

    Parameters
    ----------
    setup : ValidationSetup
        The setup the fits came from (for the truth).
    fits : iterable of FitResult
        At least two fits.

    Returns
    -------
    ValidationResult
        Statistics over *all* fits, flagged ones included (as Table 4.2, where outliers
        "correct the mean", section 4.2.6.6).

    Raises
    ------
    ConfigError
        With fewer than two fits.
    """
    fits = tuple(fits)
    if len(fits) < 2:
        raise ConfigError(f'need at least 2 fits for a spread, got {len(fits)}')
    names = fits[0].parameters.keys()
    mean, std, mu, sig, se_mu, med_se = {}, {}, {}, {}, {}, {}
    for nm in names:
        v = np.array([f.parameters[nm] for f in fits])
        truth = setup.truth[nm]
        mean[nm], std[nm] = float(v.mean()), float(v.std(ddof=1))
        mu[nm] = 100.0 * (mean[nm] - truth) / truth
        sig[nm] = 100.0 * std[nm] / truth
        se_mu[nm] = sig[nm] / np.sqrt(len(fits))
        med_se[nm] = float(100.0 * np.nanmedian([f.standard_errors[nm] for f in fits])
                           / truth)
    counts: dict[str, int] = {}
    for f in fits:
        for flag in f.flags:
            counts[flag] = counts.get(flag, 0) + 1
    return ValidationResult(
        setup=setup, trials=len(fits), mean=mean, std=std, mu_err=mu, sigma_err=sig,
        mu_err_se=se_mu, median_se=med_se,
        thesis=TABLE_4_2.get((setup.model, float(setup.speed_mps))),
        n_flagged=sum(1 for f in fits if f.flags), flag_counts=counts,
        median_wall_time_s=float(np.median([f.wall_time_s for f in fits])), fits=fits)


def default_options(model: str) -> FitOptions:
    """The identification settings of Table 4.2's rows for `model`: an identified noise
    model of order [2/2] (G_I-G_V) or [4/4] (G_VI-G_VIII), at most 8 iterations, the NMS
    states from the simulation.

    Parameters
    ----------
    model : str
        ``'G_I'`` ... ``'G_VIII'``.

    Returns
    -------
    FitOptions
        The settings.
    """
    name = get_driver_model(model).name
    order = (4, 4) if name in ('G_VI', 'G_VII', 'G_VIII') else (2, 2)
    return FitOptions(noise_order=order, max_iterations=8, nms_states='true')


def validate(model: str, speed_mps: float, trials: int, seed: int, *,
             options: FitOptions | None = None, noise_model: str | None = None,
             nms_states: str | None = None,
             map_fn: Callable[[Callable[[TrialSpec], FitResult], Iterable[TrialSpec]],
                              Iterator[FitResult]] = map,
             **setup_changes: object) -> ValidationResult:
    """Repeat simulate-and-identify on fresh roads and compare with Table 4.2.

    Parameters
    ----------
    model : str
        ``'G_I'`` ... ``'G_VIII'``.
    speed_mps : float
        U [m/s] (20 or 50 in the thesis).
    trials : int
        Number of roads (50 for G_I-G_IV in the thesis, 30 for G_V-G_VIII), >= 2.
    seed : int
        Root seed.
    options : FitOptions, optional
        Identification settings; default [2/2] (G_I-G_V) or [4/4] (G_VI-G_VIII), at most 8
        iterations, ``nms_states='true'``.
    noise_model : {'arma', 'white'}, optional
        Overrides ``options.noise_model``; ``'white'`` shows the bias of H' = 1 on
        coloured noise (section 4.2.1.2).
    nms_states : {'measured', 'true'}, optional
        Overrides ``options.nms_states``.
    map_fn : callable, optional
        ``map``-like, e.g. ``ProcessPoolExecutor().map``; must preserve order.
    **setup_changes
        Other `ValidationSetup` fields (``delay_s``, ``duration_s``, ``noise_rms_rad``,
        ``truth``, ``road``, ...).

    Returns
    -------
    ValidationResult
        mu_err and sigma_err next to the thesis's row.

    Raises
    ------
    ConfigError
        On bad settings, fewer than 2 trials, or a diverging simulation.
    IdentificationError
        If a trial produced no result.
    """
    if not (isinstance(trials, (int, np.integer)) and trials >= 2):
        raise ConfigError(f'trials must be an integer >= 2, got {trials!r}')
    opts = options if options is not None else default_options(model)
    if noise_model is not None:
        opts = replace(opts, noise_model=noise_model)
    if nms_states is not None:
        opts = replace(opts, nms_states=nms_states)
    setup = ValidationSetup(model=model, speed_mps=float(speed_mps), seed=int(seed),
                            options=opts, **setup_changes)  # type: ignore[arg-type]
    fits = list(map_fn(run_validation_trial, [TrialSpec(setup, i) for i in range(trials)]))
    if len(fits) != trials:
        raise IdentificationError(f'map_fn returned {len(fits)} results for {trials} trials')
    return summarize_validation(setup, fits)
