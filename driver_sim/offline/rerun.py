# SPDX-License-Identifier: Apache-2.0
"""Derived-model validation (Odhams 2006, section 6.3.2; issue 13): re-drive a recorded trial
with the identified driver in closed loop and compare with the recording.

The thesis identified its controllers but never simulated them against the vehicle. Here a
stored fit (`io.results_store`: the model, its weights, delay tau' and noise model
H' = C/A, Xi(eps)) drives the recorded road at the recorded speed in the core's closed loop
(`core.closed_loop.simulate_closed_loop`), its noise the identified H' driven by white
noise of RMS Xi(eps), entering where the identification measured it (the steering-wheel
angle: upsilon = delta - delta', eq. 4.12), once per seed. The recording and every re-drive
are summarised by the one trial rule (``core.trial_summary``: warm-up out, the same
window) and their steer spectra (Welch) compared.

Verdict (`CRITERION`): ``pass`` when every statistic of the recording lies within the
re-drives' mean +- 2 SD and the recorded steer spectrum lies inside the re-drives' band
(their min to max) on at least 80 % of the bins from 0.1 to 4 Hz; ``doubt`` otherwise,
naming what fell outside.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.errors import ConfigError

__all__ = ['CRITERION', 'RERUN_STATISTICS', 'Rerun', 'rerun_fit']

FloatArray = npt.NDArray[np.float64]

#: The statistics compared (keys of ``core.closed_loop.summarize`` and
#: ``analysis.trial_summary``, which share ``core.trial_summary``).
RERUN_STATISTICS = ('rms_steer_deg', 'p95_lateral_error_m', 'p95_heading_error_deg',
                    'buzzer_time_s')
#: The spectrum band compared [Hz] and the share of its bins that must lie in the band.
SPECTRUM_BAND_HZ = (0.1, 4.0)
SPECTRUM_INSIDE = 0.8
CRITERION = ('pass: every recorded statistic within the re-drives\' mean +- 2 SD, and the '
             'recorded steer spectrum inside the re-drives\' [min, max] on >= 80 % of the '
             'bins in 0.1-4 Hz; otherwise doubt')


@dataclass(frozen=True)
class Rerun:
    """One fit re-driven over its recorded trial.

    Attributes
    ----------
    model, bag : str
        The fit's model and the recording.
    seeds : int
        Re-drives (noise seeds).
    duration_s : float
        Trial time compared (the recording cut to what the road allows a re-drive) [s].
    recorded : dict
        The recording's statistics (`RERUN_STATISTICS`).
    reruns : tuple of dict
        Each re-drive's.
    freqs_hz, recorded_psd, band_low, band_high : ndarray
        Steer spectra [rad^2/Hz]: the recording's and the re-drives' min and max per bin.
    spectrum_inside : float
        Share of the bins in `SPECTRUM_BAND_HZ` where the recording lies in the band.
    verdict : str
        ``pass`` or ``doubt`` (`CRITERION`).
    outside : tuple of str
        What fell outside, for a doubt.
    """

    model: str
    bag: str
    seeds: int
    duration_s: float
    recorded: dict[str, float]
    reruns: tuple[dict[str, float], ...]
    freqs_hz: FloatArray
    recorded_psd: FloatArray
    band_low: FloatArray
    band_high: FloatArray
    spectrum_inside: float
    verdict: str
    outside: tuple[str, ...]

    def spread(self, name: str) -> tuple[float, float]:
        """(mean, SD) of statistic `name` over the re-drives."""
        v = np.array([r[name] for r in self.reruns])
        return float(np.mean(v)), float(np.std(v, ddof=1)) if v.size > 1 else 0.0

    def row(self) -> dict[str, Any]:
        """A table row: recorded, re-driven mean +- SD, verdict."""
        out: dict[str, Any] = {'bag': self.bag, 'model': self.model, 'seeds': self.seeds,
                               'duration_s': round(self.duration_s, 2)}
        for name in RERUN_STATISTICS:
            mean, sd = self.spread(name)
            out[f'{name}_recorded'] = self.recorded[name]
            out[f'{name}_rerun_mean'] = mean
            out[f'{name}_rerun_sd'] = sd
        out.update(spectrum_inside=self.spectrum_inside, verdict=self.verdict,
                   outside='; '.join(self.outside))
        return out


def _cut(trial: Any, until_s: float) -> Any:
    """`trial` with every stream cut to stamps <= `until_s`."""
    streams = {t: {k: v[s['time_s'] <= until_s + 1e-9] for k, v in s.items()}
               for t, s in trial.streams.items()}
    return dataclasses.replace(trial, streams=streams)


def _psd(x: FloatArray, period_s: float) -> tuple[FloatArray, FloatArray]:
    from scipy import signal

    f, p = signal.welch(x - np.mean(x), fs=1.0 / period_s, nperseg=min(256, x.size))
    return np.asarray(f), np.asarray(p)


def rerun_fit(row: dict[str, Any], trial: Any, *, seeds: int = 10, seed: int = 0) -> Rerun:
    """Re-drive `trial` with the fit `row` over `seeds` noise seeds (module docstring).

    Parameters
    ----------
    row : dict
        A results-store row (``ResultsStore.fit(id)``) of a fixed-speed trial.
    trial : io.trial_data.TrialData
        Its recording (``load_trial(row['bag_path'])``).
    seeds : int, optional
        Re-drives (>= 2: the spread needs two).
    seed : int, optional
        First noise seed.

    Returns
    -------
    Rerun

    Raises
    ------
    ConfigError
        On too few seeds, a row without a fit, or a trial the re-drive cannot cover.
    """
    from scipy import signal

    from driver_sim.analysis.trial_identification import identification_data_from_trial
    from driver_sim.analysis.trial_summary import trial_summary
    from driver_sim.core.closed_loop import simulate_closed_loop, summarize
    from driver_sim.core.lqr_driver import VirtualDriverParams
    from driver_sim.core.noise import NoiseParams
    from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
    from driver_sim.io.params_file import vehicle_from_mapping
    from driver_sim.offline.stored_fit import driver_params_of, noise_model_of

    if not (isinstance(seeds, int) and seeds >= 2):
        raise ConfigError(f'seeds must be an integer >= 2 (the spread needs two), got {seeds!r}')
    if row.get('status') == 'error' or row.get('q_y') is None:
        raise ConfigError(f"fit {row.get('id')} has no estimate ({row.get('message', '')}); "
                          'choose an ok or flagged fit (driver-sim results show)')
    info, road = trial.metadata, trial.road
    speed = float(info.speed_mps)
    if speed <= 0.0 or road is None:
        raise ConfigError(f'{trial.path}: a re-drive needs a fixed-speed trial with its road')
    vehicle = (vehicle_from_mapping(info.vehicle, source=f'{trial.path} metadata')
               if info.vehicle else DEFAULT_VEHICLE)
    driver = driver_params_of(row)
    period = driver.sample_period_s
    t = trial.stream('vehicle_state')['time_s']
    t0 = float(t[0])
    # the recording as far as a re-drive can follow it (the preview must stay on the road)
    room_s = (road.s_m[-1] - speed * driver.preview_time_s) / speed - 2.0 * period
    duration = float(np.floor(min(float(t[-1]) - t0, room_s) / period) * period)
    if duration <= info.warmup_s + 10.0:
        raise ConfigError(f'{trial.path}: only {duration:.1f} s can be re-driven, not more than '
                          f'the {info.warmup_s:g} s warm-up + 10 s')
    recorded_trial = _cut(trial, t0 + duration)
    width = vehicle.vehicle_width_m
    recorded = {k: trial_summary(recorded_trial, vehicle_width_m=width)[k]
                for k in RERUN_STATISTICS}
    steer = identification_data_from_trial(recorded_trial).steer_wheel_angle_rad
    freqs, rec_psd = _psd(steer, period)
    noise = noise_model_of(row)
    xi_eps = np.deg2rad(float(row['xi_eps_deg']))
    params = VirtualDriverParams(driver, loop_delay_s=float(row['delay_s']),
                                 noise=NoiseParams(0.0), noise_entry='steer')
    n = int(round(duration / period))
    reruns, psds = [], []
    for k in range(seeds):
        rng = np.random.default_rng([seed, k])
        eta = signal.lfilter(noise.ma, noise.ar, rng.normal(0.0, xi_eps, n))
        sim = simulate_closed_loop(road, params, speed_mps=speed, duration_s=duration,
                                   rng=rng, vehicle=vehicle, noise_rad=eta)
        fig = summarize(sim, vehicle_width_m=width, skip_s=info.warmup_s)
        reruns.append({k2: fig[k2] for k2 in RERUN_STATISTICS})
        keep = sim.time_s >= info.warmup_s - 1e-9
        psds.append(_psd(sim.steer_wheel_angle_rad[keep], period)[1])
    band = np.array(psds)
    lo, hi = band.min(axis=0), band.max(axis=0)
    sel = (freqs >= SPECTRUM_BAND_HZ[0]) & (freqs <= SPECTRUM_BAND_HZ[1])
    inside = float(np.mean((rec_psd[sel] >= lo[sel]) & (rec_psd[sel] <= hi[sel])))
    outside = []
    for name in RERUN_STATISTICS:
        v = np.array([r[name] for r in reruns])
        mean, sd = float(np.mean(v)), float(np.std(v, ddof=1))
        if abs(recorded[name] - mean) > 2.0 * sd + 1e-12:
            outside.append(f'{name} {recorded[name]:.4g} vs {mean:.4g} +- {2 * sd:.2g}')
    if inside < SPECTRUM_INSIDE:
        outside.append(f'steer spectrum inside the band on {100 * inside:.0f} % of the bins')
    return Rerun(model=str(row['model']), bag=str(trial.path), seeds=seeds,
                 duration_s=duration, recorded=recorded, reruns=tuple(reruns),
                 freqs_hz=freqs, recorded_psd=rec_psd, band_low=lo, band_high=hi,
                 spectrum_inside=inside, verdict='doubt' if outside else 'pass',
                 outside=tuple(outside))
