# SPDX-License-Identifier: Apache-2.0
"""One trial summary: which samples count, time out of lane, duration, rho_95 (section 5.4.1).

The rule, shared by the simulation summary (``core.closed_loop.summarize``), the bag summary
(``analysis.trial_summary``) and the lateral-error monitor's live figures
(`RunningTrialSummary`):

* **Which samples count.** A sample at time t counts when ``t - t_0 >= warmup_s`` (to within
  `WARMUP_TOLERANCE_S`), t_0 being the trial's first sample (its tick 0); the warm-up of
  section 5.1.2 is left out of every figure.
* **Each sample holds until the next.** Sample i stands for ``[t_i, t_{i+1})``; the last sample
  that counts ends the trial, so it holds for no time. This needs no nominal period and is
  what a live monitor can add up as samples arrive (the time since the previous sample is
  credited to the previous sample's state).
* **Time out of lane** (the buzzer time) = ``sum_i (t_{i+1} - t_i)`` over the samples that
  count and are out of lane (``core.lateral_error.lane_departure``).
* **Duration** = ``t_last - t_first`` of the samples that count: the time they cover, warm-up
  excluded. So ``0 <= buzzer_time_s <= duration_s``.
* **RMS and percentiles** are of the samples that count, each sample weighted alike (uniform
  sampling), percentiles of the absolute values by linear interpolation (``np.percentile``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from driver_sim.core.conventions import DEG_PER_RAD
from driver_sim.errors import ConfigError

__all__ = ['SUMMARY_PERCENTILE', 'WARMUP_TOLERANCE_S', 'RunningTrialSummary', 'abs_percentile',
           'counted_samples', 'covered_duration_s', 'hold_times_s', 'path_error_figures',
           'rms', 'steer_figures', 'time_out_of_lane_s', 'trial_figures']

FloatArray = npt.NDArray[np.float64]

#: The percentile of the summary figures (rho_95, section 5.4.1).
SUMMARY_PERCENTILE = 95.0

#: A sample this close before the end of the warm-up still counts [s]: bag stamps are rounded
#: to 1 ns and ``k T`` is not exact in floating point, so a sample meant to fall on the end of
#: the warm-up counts on every path alike. Far below any sample period (2 ms at 500 Hz).
WARMUP_TOLERANCE_S = 1e-6


def counted_samples(time_s: npt.ArrayLike, start_s: float, warmup_s: float,
                    ) -> npt.NDArray[np.bool_]:
    """Which samples count: those at least `warmup_s` after the trial's start.

    Parameters
    ----------
    time_s : array_like
        Sample times t [s] (a scalar gives a 0-d array).
    start_s : float
        t_0, the time of the trial's first sample (tick 0) [s].
    warmup_s : float
        The warm-up left out (section 5.1.2) [s], >= 0.

    Returns
    -------
    ndarray of bool
        True where ``t - t_0 >= warmup_s - WARMUP_TOLERANCE_S``, same shape as `time_s`.
    """
    t = np.asarray(time_s, dtype=float)
    return np.asarray(t - float(start_s) >= float(warmup_s) - WARMUP_TOLERANCE_S)


def hold_times_s(time_s: npt.ArrayLike) -> FloatArray:
    """How long each sample holds: until the next sample; the last holds for no time.

    Parameters
    ----------
    time_s : (n,) array_like
        Non-decreasing sample times [s].

    Returns
    -------
    (n,) ndarray
        ``t_{i+1} - t_i``, and 0 for the last sample [s].
    """
    t = np.asarray(time_s, dtype=float)
    return np.diff(t, append=t[-1:]) if t.size else np.zeros(0)


def time_out_of_lane_s(time_s: npt.ArrayLike, out_of_lane: npt.ArrayLike) -> float:
    """The buzzer time: how long the samples out of lane hold (`hold_times_s`) [s].

    Parameters
    ----------
    time_s : (n,) array_like
        Non-decreasing sample times [s].
    out_of_lane : (n,) array_like of bool
        The buzzer state at each sample (``core.lateral_error.lane_departure``).

    Returns
    -------
    float
        ``sum (t_{i+1} - t_i)`` over the samples out of lane [s].
    """
    out = np.asarray(out_of_lane, dtype=bool)
    hold = hold_times_s(time_s)
    _same_length(hold.size, out.size, 'out_of_lane')
    return float(np.sum(hold[out]))


def covered_duration_s(time_s: npt.ArrayLike) -> float:
    """The time the samples cover, ``t_last - t_first`` (0 for fewer than two) [s].

    Parameters
    ----------
    time_s : (n,) array_like
        Non-decreasing sample times [s].

    Returns
    -------
    float
        Duration [s].
    """
    t = np.asarray(time_s, dtype=float)
    return float(t[-1] - t[0]) if t.size else 0.0


def rms(x: npt.ArrayLike) -> float:
    """Root mean square of the samples `x`, each weighted alike.

    Parameters
    ----------
    x : (n,) array_like
        Samples; nonempty.

    Returns
    -------
    float
        ``sqrt(mean(x^2))``, in the unit of `x`.
    """
    v = _nonempty(x, 'an RMS')
    return float(np.sqrt(np.mean(v ** 2)))


def abs_percentile(x: npt.ArrayLike, percentile: float = SUMMARY_PERCENTILE) -> float:
    """The `percentile` of ``|x|`` (linear interpolation, ``np.percentile``); `x` nonempty.

    Parameters
    ----------
    x : (n,) array_like
        Samples.
    percentile : float, optional
        In [0, 100] (95: rho_95 of section 5.4.1).

    Returns
    -------
    float
        The percentile, in the unit of `x`.
    """
    return float(np.percentile(np.abs(_nonempty(x, 'a percentile')), percentile))


def steer_figures(steer_wheel_angle_rad: npt.ArrayLike) -> dict[str, float]:
    """RMS and 95th percentile of the steering-wheel angle over the samples that count.

    Parameters
    ----------
    steer_wheel_angle_rad : (n,) array_like
        delta at the samples that count [rad]; nonempty.

    Returns
    -------
    dict
        ``rms_steer_deg``, ``p95_steer_deg`` [deg] (degrees only in summaries, STYLE R6).

    Raises
    ------
    ConfigError
        If no sample counts (the warm-up is as long as the trial).
    """
    steer = _nonempty(steer_wheel_angle_rad, 'the steer figures')
    return {'rms_steer_deg': rms(steer) * DEG_PER_RAD,
            'p95_steer_deg': abs_percentile(steer) * DEG_PER_RAD}


def path_error_figures(time_s: npt.ArrayLike, lateral_error_m: npt.ArrayLike,
                       heading_error_rad: npt.ArrayLike, out_of_lane: npt.ArrayLike,
                       ) -> dict[str, float]:
    """rho_95 of |e_y| and |heading error| and the time out of lane, over the samples that count.

    Parameters
    ----------
    time_s : (n,) array_like
        Times of the samples that count [s], non-decreasing.
    lateral_error_m : (n,) array_like
        e_y [m]; nonempty.
    heading_error_rad : (n,) array_like
        Heading error [rad].
    out_of_lane : (n,) array_like of bool
        Buzzer state.

    Returns
    -------
    dict
        ``p95_lateral_error_m``, ``p95_heading_error_deg``, ``buzzer_time_s``.

    Raises
    ------
    ConfigError
        If no sample counts, or the arrays differ in length.
    """
    e = _nonempty(lateral_error_m, 'the path-error figures')
    h = np.asarray(heading_error_rad, dtype=float)
    _same_length(e.size, h.size, 'heading_error_rad')
    _same_length(e.size, np.asarray(time_s).size, 'time_s')
    return {'p95_lateral_error_m': abs_percentile(e),
            'p95_heading_error_deg': abs_percentile(h) * DEG_PER_RAD,
            'buzzer_time_s': time_out_of_lane_s(time_s, out_of_lane)}


def trial_figures(time_s: npt.ArrayLike, steer_wheel_angle_rad: npt.ArrayLike,
                  lateral_error_m: npt.ArrayLike, heading_error_rad: npt.ArrayLike,
                  out_of_lane: npt.ArrayLike) -> dict[str, float]:
    """The summary of the samples that count, all on one time axis (see the module docstring).

    Parameters
    ----------
    time_s : (n,) array_like
        Times of the samples that count [s], non-decreasing.
    steer_wheel_angle_rad : (n,) array_like
        delta [rad].
    lateral_error_m : (n,) array_like
        e_y [m].
    heading_error_rad : (n,) array_like
        Heading error [rad].
    out_of_lane : (n,) array_like of bool
        Buzzer state.

    Returns
    -------
    dict
        ``rms_steer_deg``, ``p95_steer_deg``, ``p95_lateral_error_m``,
        ``p95_heading_error_deg``, ``buzzer_time_s``, ``duration_s``.

    Raises
    ------
    ConfigError
        If no sample counts, or the arrays differ in length.
    """
    steer = np.asarray(steer_wheel_angle_rad, dtype=float)
    _same_length(np.asarray(time_s).size, steer.size, 'steer_wheel_angle_rad')
    return {**steer_figures(steer),
            **path_error_figures(time_s, lateral_error_m, heading_error_rad, out_of_lane),
            'duration_s': covered_duration_s(time_s)}


def _nonempty(x: npt.ArrayLike, what: str) -> FloatArray:
    v = np.asarray(x, dtype=float)
    if v.size == 0:
        raise ConfigError(f'{what}: no sample counts (none after the warm-up); the warm-up '
                          '(warmup_s, --skip-s) is as long as the trial: shorten it')
    return v


def _same_length(n: int, m: int, name: str) -> None:
    if n != m:
        raise ConfigError(f'{name} has {m} samples where {n} were expected; give one value '
                          'per sample')


class RunningTrialSummary:
    """`trial_figures` kept up to date sample by sample (the lateral-error monitor's figures).

    The caller adds only the samples that count (`counted_samples`). The time out of lane
    and the duration are updated in O(1) per sample by the same rule (the time since the
    previous sample is credited to that sample's state); the percentiles are recomputed every
    `refresh` samples, so a 500 Hz caller pays O(1) on most calls. `figures` gives exactly
    `trial_figures` of the samples added. Samples are kept in growing arrays (a 4 km trial
    at 500 Hz is ~100k samples).

    Parameters
    ----------
    percentile : float
        Which percentile the live `p_lateral_error_m` and `p_heading_error_rad` are (95).
    refresh : int
        Recompute those after this many new samples (250: every 0.5 s at 500 Hz).

    Attributes
    ----------
    buzzer_time_s : float
        Time out of lane so far [s].
    duration_s : float
        Time covered so far [s].
    p_lateral_error_m, p_heading_error_rad : float
        The `percentile` of |e_y| [m] and |heading error| [rad] at the last refresh.
    """

    def __init__(self, percentile: float = SUMMARY_PERCENTILE, refresh: int = 250) -> None:
        if not 0.0 <= percentile <= 100.0:
            raise ConfigError(f'percentile must be in [0, 100], got {percentile!r}')
        if refresh < 1:
            raise ConfigError(f'refresh must be >= 1 samples, got {refresh!r}')
        self.percentile, self.refresh = float(percentile), int(refresh)
        self.reset()

    def reset(self) -> None:
        """Forget everything (new trial)."""
        # rows: t, e_y, heading error, steer, out of lane (0/1)
        self._buf = np.empty((5, 4096))
        self._n = 0
        self.buzzer_time_s = 0.0
        self.duration_s = 0.0
        self.p_lateral_error_m = 0.0
        self.p_heading_error_rad = 0.0

    @property
    def samples(self) -> int:
        """How many samples have been added."""
        return self._n

    def add(self, time_s: float, lateral_error_m: float, heading_error_rad: float,
            out_of_lane: bool, steer_wheel_angle_rad: float = 0.0) -> None:
        """One sample that counts, at `time_s` (not before the previous one) [s, m, rad]."""
        n = self._n
        if n == self._buf.shape[1]:
            self._buf = np.concatenate((self._buf, np.empty_like(self._buf)), axis=1)
        if n:
            t_prev, out_prev = self._buf[0, n - 1], self._buf[4, n - 1]
            if out_prev:
                self.buzzer_time_s += float(time_s - t_prev)
            self.duration_s = float(time_s - self._buf[0, 0])
        self._buf[:, n] = (time_s, lateral_error_m, heading_error_rad, steer_wheel_angle_rad,
                           1.0 if out_of_lane else 0.0)
        self._n = n + 1
        if self._n % self.refresh == 0 or self._n < 20:
            self.update()

    def update(self) -> None:
        """Recompute the live percentiles now."""
        if self._n:
            p = np.percentile(np.abs(self._buf[1:3, :self._n]), self.percentile, axis=1)
            self.p_lateral_error_m, self.p_heading_error_rad = float(p[0]), float(p[1])

    def figures(self) -> dict[str, float]:
        """`trial_figures` of every sample added (ConfigError if none was)."""
        b = self._buf[:, :self._n]
        return trial_figures(b[0], b[3], b[1], b[2], b[4] != 0.0)
