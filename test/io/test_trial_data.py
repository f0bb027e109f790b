# SPDX-License-Identifier: Apache-2.0
"""One trial summary on three paths: a simulated run, its bag, and the monitor's accumulator."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.analysis.trial_summary import trial_summary
from driver_sim.core.closed_loop import simulate_closed_loop, summarize
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.free_speed import simulate_free_speed
from driver_sim.core.lateral_error import lane_departure
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.core.speed_control import SpeedChoiceParams
from driver_sim.core.trial_summary import RunningTrialSummary, counted_samples, rms
from driver_sim.errors import ConfigError, DriverSimWarning
from driver_sim.io.simulation_file import write_simulation_bag
from driver_sim.io.trial_data import load_trial

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')

#: A noisy driver on a narrow lane (W = 2.6 m, W_v = 2 m: margin 0.3 m) leaves it often.
DRIVER = VirtualDriverParams(DriverParams('G_I', q_y=0.05, q_theta=5.0), loop_delay_s=0.2,
                             noise=NoiseParams(np.deg2rad(8.0), 'M'))
#: Free speed needs a driver stable down to 5 m/s: the typical one of Table 5.4.
TYPICAL = VirtualDriverParams(DriverParams('G_I', q_y=0.140, q_theta=19.4), loop_delay_s=0.2,
                              noise=NoiseParams(np.deg2rad(7.24), 'M'))
ROAD = RandomRoadParams(width_m=2.6)
WARMUP_S, DURATION_S, W_V = 4.0, 16.0, 2.0

SHARED = ('p95_lateral_error_m', 'p95_heading_error_deg', 'buzzer_time_s', 'duration_s')


def _live(result, warmup_s: float) -> RunningTrialSummary:
    """The monitor's path: every sample offered in order, those that count added."""
    run = RunningTrialSummary()
    out = lane_departure(result.lateral_error_m, result.lane_width_m, W_V)
    t0 = float(result.time_s[0])
    for k, t in enumerate(result.time_s.tolist()):
        if counted_samples(t, t0, warmup_s):
            run.add(t, float(result.lateral_error_m[k]), float(result.heading_error_rad[k]),
                    bool(out[k]), float(result.steer_wheel_angle_rad[k]))
    return run


def test_a_run_its_bag_and_the_running_summary_agree(tmp_path):
    rng = np.random.default_rng(7)
    road = random_road(700.0, ROAD, rng=rng)
    result = simulate_closed_loop(road, DRIVER, speed_mps=20.0, duration_s=DURATION_S, rng=rng)
    direct = summarize(result, vehicle_width_m=W_V, skip_s=WARMUP_S)
    bag = write_simulation_bag(result, road, DRIVER, tmp_path / 'run', warmup_s=WARMUP_S,
                               vehicle_width_m=W_V)
    data = load_trial(bag)
    from_bag = trial_summary(data, vehicle_width_m=W_V)
    run = _live(result, WARMUP_S)
    live = run.figures()

    T = result.sample_period_s
    n, k0 = result.time_s.size, int(round(WARMUP_S / T))
    # duration: the time the samples after the warm-up cover, 12 s less the last sample's T
    assert_allclose(direct['duration_s'], (n - 1 - k0) * T, rtol=1e-12)
    assert_allclose(direct['duration_s'], DURATION_S - WARMUP_S - T, rtol=1e-12)
    assert 1.0 < direct['buzzer_time_s'] < direct['duration_s']     # departures to count
    for key in SHARED:
        assert_allclose(from_bag[key], direct[key], rtol=1e-9, atol=1e-9, err_msg=key)
        assert_allclose(live[key], direct[key], rtol=1e-12, atol=1e-12, err_msg=key)
    assert_allclose([run.buzzer_time_s, run.duration_s],
                    [direct['buzzer_time_s'], direct['duration_s']], rtol=1e-12)
    assert live['rms_steer_deg'] == direct['rms_steer_deg']
    assert live['p95_steer_deg'] == direct['p95_steer_deg']
    # the bag's vehicle states carry the angle held over the step ending at each state
    # (steer[k - 1]), so their steer figures are those of the samples one step earlier
    steer = result.steer_wheel_angle_rad
    assert_allclose(from_bag['rms_steer_deg'], np.rad2deg(rms(steer[k0 - 1:n - 1])),
                    rtol=1e-12)
    assert_allclose(from_bag['rms_steer_deg'], direct['rms_steer_deg'], rtol=0.02)
    assert from_bag['states'] == n and from_bag['mean_speed_mps'] == 20.0
    # the recorded warm-up flags follow the same rule
    le = data.stream('lateral_error')
    assert le['warmup'].tolist() == (np.arange(n) < k0).tolist()


def test_bag_summary_leaves_the_warm_up_out_of_the_duration(tmp_path):
    """Before the one rule, a bag's duration_s ran from its first state, warm-up included."""
    rng = np.random.default_rng(3)
    road = random_road(700.0, ROAD, rng=rng)
    result = simulate_closed_loop(road, DRIVER, speed_mps=20.0, duration_s=DURATION_S, rng=rng)
    for warm in (0.0, WARMUP_S):
        bag = write_simulation_bag(result, road, DRIVER, tmp_path / f'w{warm:g}', warmup_s=warm)
        s = trial_summary(load_trial(bag))
        assert_allclose(s['duration_s'], result.time_s[-1] - warm, rtol=1e-9)
        assert_allclose(s['duration_s'], summarize(result, skip_s=warm)['duration_s'],
                        rtol=1e-9)


def test_a_free_speed_run_and_its_bag_agree(tmp_path):
    rng = np.random.default_rng(5)
    road = random_road(1500.0, ROAD, rng=rng)
    result = simulate_free_speed(road, TYPICAL, SpeedChoiceParams(), rng=rng,
                                 initial_speed_mps=15.0, max_duration_s=20.0)
    direct = summarize(result, vehicle_width_m=W_V, skip_s=WARMUP_S)
    assert 1.0 < direct['buzzer_time_s'] < direct['duration_s']
    from_bag = trial_summary(load_trial(write_simulation_bag(
        result, road, TYPICAL, tmp_path / 'free', warmup_s=WARMUP_S, vehicle_width_m=W_V)),
        vehicle_width_m=W_V)
    live = _live(result, WARMUP_S).figures()
    for key in SHARED:
        assert_allclose(from_bag[key], direct[key], rtol=1e-9, atol=1e-9, err_msg=key)
        assert_allclose(live[key], direct[key], rtol=1e-12, atol=1e-12, err_msg=key)
    keep = result.time_s >= WARMUP_S - 1e-9
    assert_allclose(from_bag['mean_speed_mps'], np.mean(result.speed_mps[keep]), rtol=1e-12)


def test_a_bag_shorter_than_its_warm_up_says_so(tmp_path):
    rng = np.random.default_rng(1)
    road = random_road(400.0, ROAD, rng=rng)
    result = simulate_closed_loop(road, DRIVER, speed_mps=20.0, duration_s=2.0, rng=rng)
    bag = write_simulation_bag(result, road, DRIVER, tmp_path / 'short', warmup_s=5.0)
    with pytest.raises(ConfigError, match='no sample counts.*warm-up'):
        trial_summary(load_trial(bag))
