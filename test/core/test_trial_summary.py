# SPDX-License-Identifier: Apache-2.0
"""The one trial-summary rule: which samples count, hold until the next, rho_95 (5.4.1)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.trial_summary import (
    WARMUP_TOLERANCE_S,
    RunningTrialSummary,
    abs_percentile,
    counted_samples,
    covered_duration_s,
    hold_times_s,
    path_error_figures,
    steer_figures,
    time_out_of_lane_s,
    trial_figures,
)
from driver_sim.errors import ConfigError

# irregular times, as a real-time graph stamps them
TIME = np.array([0.0, 0.1, 0.25, 0.3, 0.7, 1.0])
OUT = np.array([False, True, True, False, True, True])


def test_each_sample_holds_until_the_next_and_the_last_for_no_time():
    assert_allclose(hold_times_s(TIME), [0.1, 0.15, 0.05, 0.4, 0.3, 0.0], rtol=1e-12)
    # out at 0.1 (0.15 s), 0.25 (0.05 s), 0.7 (0.3 s); the last one ends the trial
    assert_allclose(time_out_of_lane_s(TIME, OUT), 0.5, rtol=1e-12)
    assert covered_duration_s(TIME) == 1.0
    assert covered_duration_s([3.0]) == 0.0 and covered_duration_s([]) == 0.0
    assert hold_times_s([]).size == 0 and time_out_of_lane_s([], []) == 0.0


def test_the_buzzer_time_never_exceeds_the_duration():
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.001, 0.02, 500))
    assert time_out_of_lane_s(t, np.ones(500, bool)) == pytest.approx(covered_duration_s(t))
    assert 0.0 < time_out_of_lane_s(t, rng.random(500) < 0.3) < covered_duration_s(t)


def test_samples_count_from_the_end_of_the_warm_up_to_within_a_microsecond():
    t0, warm = 5.0, 10.0
    t = t0 + np.array([0.0, 9.99, 10.0 - WARMUP_TOLERANCE_S / 2, 10.0, 10.01])
    assert counted_samples(t, t0, warm).tolist() == [False, False, True, True, True]
    # the end of the warm-up as k T and as a bag stamp rounded to 1 ns are the same sample
    k_T = 0.002 * np.arange(6000)
    stamped = np.round(k_T * 1e9) * 1e-9
    assert np.array_equal(counted_samples(k_T, 0.0, 10.0), counted_samples(stamped, 0.0, 10.0))
    assert np.count_nonzero(counted_samples(k_T, 0.0, 10.0)) == 1000
    assert not counted_samples(t0 + 1.0, t0, warm) and counted_samples(t0 + 11.0, t0, warm)
    assert counted_samples(t, t0, 0.0).all()


def test_figures_in_closed_form():
    steer = np.deg2rad([3.0, -4.0, 0.0, 12.0, 0.0, 0.0])
    e = np.array([0.0, 0.8, -0.9, 0.1, 1.2, -1.0])
    h = np.deg2rad(np.linspace(-2.0, 3.0, 6))
    fig = trial_figures(TIME, steer, e, h, OUT)
    assert list(fig) == ['rms_steer_deg', 'p95_steer_deg', 'p95_lateral_error_m',
                         'p95_heading_error_deg', 'buzzer_time_s', 'duration_s']
    assert_allclose(fig['rms_steer_deg'], np.sqrt((9 + 16 + 144) / 6), rtol=1e-12)
    # 95th percentile of |steer| [0, 0, 0, 3, 4, 12] by linear interpolation: 4 + 0.75 * 8
    assert_allclose(fig['p95_steer_deg'], 10.0, rtol=1e-12)
    assert_allclose(fig['p95_lateral_error_m'], 1.0 + 0.75 * 0.2, rtol=1e-12)
    assert_allclose(fig['p95_heading_error_deg'], np.percentile([2, 1, 0, 1, 2, 3], 95),
                    rtol=1e-12)
    assert_allclose([fig['buzzer_time_s'], fig['duration_s']], [0.5, 1.0], rtol=1e-12)
    assert steer_figures(steer) == {k: fig[k] for k in ('rms_steer_deg', 'p95_steer_deg')}
    assert path_error_figures(TIME, e, h, OUT)['buzzer_time_s'] == fig['buzzer_time_s']
    assert abs_percentile([-1.0, 1.0], 50.0) == 1.0


def test_nothing_after_the_warm_up_or_mismatched_arrays_fail_clearly():
    with pytest.raises(ConfigError, match='no sample counts.*warmup_s'):
        trial_figures([], [], [], [], [])
    with pytest.raises(ConfigError, match='heading_error_rad has 2 samples where 3'):
        path_error_figures([0.0, 1.0, 2.0], [0.0, 0.1, 0.2], [0.0, 0.1], [False] * 3)
    with pytest.raises(ConfigError, match='out_of_lane has 1 samples where 3'):
        time_out_of_lane_s([0.0, 1.0, 2.0], [True])
    with pytest.raises(ConfigError, match='no sample counts'):
        RunningTrialSummary().figures()
    with pytest.raises(ConfigError, match='percentile must be in'):
        RunningTrialSummary(120.0)
    with pytest.raises(ConfigError, match='refresh must be'):
        RunningTrialSummary(refresh=0)


def _random_trial(n: int, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    t = 3.0 + np.cumsum(rng.uniform(0.001, 0.004, n))
    e = 0.6 * np.sin(t) + 0.2 * rng.standard_normal(n)
    h = 0.02 * rng.standard_normal(n)
    steer = 0.1 * rng.standard_normal(n)
    return t, e, h, np.abs(e) > 0.75, steer


def test_running_summary_is_the_batch_summary_sample_by_sample():
    """Live buzzer and duration agree at every sample; the figures at the end exactly."""
    t, e, h, out, steer = _random_trial(9000, 1)       # grows its buffers past 4096
    run = RunningTrialSummary(refresh=250)
    for k in range(t.size):
        run.add(float(t[k]), float(e[k]), float(h[k]), bool(out[k]), float(steer[k]))
        if k % 97 == 0 or k < 5:
            assert run.buzzer_time_s == pytest.approx(
                time_out_of_lane_s(t[:k + 1], out[:k + 1]), rel=1e-12, abs=1e-12)
            assert run.duration_s == pytest.approx(covered_duration_s(t[:k + 1]), rel=1e-12)
        if (k + 1) % 250 == 0 or k < 19:
            # refreshed now: the live percentiles are those of everything so far
            assert run.p_lateral_error_m == abs_percentile(e[:k + 1])
            assert run.p_heading_error_rad == abs_percentile(h[:k + 1])
    assert run.samples == t.size
    assert run.figures() == trial_figures(t, steer, e, h, out)
    assert run.buzzer_time_s == pytest.approx(run.figures()['buzzer_time_s'], rel=1e-12)
    assert 1.0 < run.buzzer_time_s < run.duration_s      # a test with departures in it
    run.reset()
    assert (run.samples, run.buzzer_time_s, run.duration_s, run.p_lateral_error_m) == (0, 0, 0, 0)


def test_running_percentiles_are_stale_between_refreshes():
    """Between refreshes the live p95 is that of the last refresh (O(1) per 500 Hz sample)."""
    run = RunningTrialSummary(refresh=50)
    for k in range(60):
        run.add(0.01 * k, 0.0 if k < 50 else 5.0, 0.0, False)
    assert run.p_lateral_error_m == 0.0
    run.update()
    assert run.p_lateral_error_m == abs_percentile([0.0] * 50 + [5.0] * 10)


def test_running_summary_at_another_percentile():
    run = RunningTrialSummary(50.0)
    for k, v in enumerate([1.0, -2.0, 3.0]):
        run.add(float(k), v, v / 10, False)
    assert (run.p_lateral_error_m, run.p_heading_error_rad) == (2.0, pytest.approx(0.2))
    # the summary figures stay rho_95, whatever the live percentile
    assert run.figures()['p95_lateral_error_m'] == abs_percentile([1.0, 2.0, 3.0], 95.0)
