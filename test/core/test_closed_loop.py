# SPDX-License-Identifier: Apache-2.0
"""Tests of the closed-loop simulation, Odhams (2006) section 3.4.1, Figure 4.19, Table 4.1."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.closed_loop import SimulationResult, simulate_closed_loop, summarize
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road import Road
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.errors import ConfigError, DriverSimWarning

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')

#: Table 4.1 / Table 5.1 caption: kappa = 5e-5, gamma = -2, chi_cut = 0.05, 4 m spacing.
TABLE_4_1_ROAD = RandomRoadParams(psd_magnitude=5e-5, psd_exponent=-2.0,
                                  cutoff_cycles_per_m=0.05, spacing_m=4.0)
G_I = VirtualDriverParams(driver=DriverParams('G_I', q_y=0.05, q_theta=5.0))


def _run(params=G_I, *, seed=0, duration=30.0, road_length=800.0, **kw) -> SimulationResult:
    rng = np.random.default_rng(seed)
    road = random_road(road_length, TABLE_4_1_ROAD, rng=rng)
    return simulate_closed_loop(road, params, speed_mps=20.0, duration_s=duration, rng=rng,
                                **kw)


def test_noise_free_g_i_steers_11_5_degrees_rms_on_the_validation_roads():
    """ACCEPTANCE. Tables 4.1 and 5.1: Xi(delta_e = 0) = 11.5 deg for G_I {0.05, 5}, no
    noise, 20 m/s, on kappa = 5e-5, gamma = -2, chi_cut = 0.05 roads (thesis_readings: this
    pins the one-sided PSD normalisation of eq. 4.24).

    Mean of the RMS steering-wheel angle over 20 seeds of 100 s: achieved 11.12 deg (seed
    to seed s.d. 1.1 deg); asserted 11.5 +- 1 deg.
    """
    rms = []
    for seed in range(20):
        result = _run(seed=seed, duration=100.0, road_length=2100.0)
        rms.append(summarize(result)['rms_steer_deg'])
    mean = float(np.mean(rms))
    assert 10.5 <= mean <= 12.5, mean
    assert np.std(rms) > 0.1       # the seeds do give different roads


def test_same_seed_gives_the_identical_run():
    noisy = VirtualDriverParams(driver=DriverParams('G_I'), noise=NoiseParams(rms_rad=0.17))
    a = _run(noisy, seed=4, duration=10.0, road_length=400.0)
    b = _run(noisy, seed=4, duration=10.0, road_length=400.0)
    c = _run(noisy, seed=5, duration=10.0, road_length=400.0)
    for name in ('x_m', 'y_m', 'steer_wheel_angle_rad', 'noise_rad', 'lateral_error_m',
                 'preview_offsets_m'):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.allclose(a.steer_wheel_angle_rad, c.steer_wheel_angle_rad)


def test_sample_scaled_noise_has_exactly_the_requested_rms():
    """Section 4.2: Xi(eta) = 10 deg exactly over the run ('sample' scaling)."""
    noisy = VirtualDriverParams(driver=DriverParams('G_I'),
                                noise=NoiseParams(rms_rad=np.deg2rad(10.0)))
    s = summarize(_run(noisy, duration=20.0, road_length=600.0))
    assert_allclose(s['rms_noise_deg'], 10.0, rtol=1e-10)


def test_held_and_continuous_nms_coupling_agree_closely_for_g_vii():
    """G_VII at 20 m/s: the vehicle sees the NMS output held at 20 Hz ('held', the ROS
    graph) or continuous (eq. 3.37, the thesis). Achieved over 40 s: RMS steer 8.60 vs
    8.79 deg (2.3 %), sample-wise difference 4 % of the RMS; asserted 5 % and 8 %."""
    params = VirtualDriverParams(driver=DriverParams('G_VII'))
    cont = _run(params, seed=3, duration=40.0, road_length=1000.0, nms_coupling='continuous')
    held = _run(params, seed=3, duration=40.0, road_length=1000.0, nms_coupling='held')
    a, b = cont.steer_wheel_angle_rad, held.steer_wheel_angle_rad
    rms = lambda x: float(np.sqrt(np.mean(x ** 2)))  # noqa: E731
    assert abs(rms(a) - rms(b)) < 0.05 * rms(a)
    assert rms(a - b) < 0.08 * rms(a)
    assert rms(a - b) > 1e-4 * rms(a)     # they are different couplings
    assert rms(cont.lateral_error_m - held.lateral_error_m) < 0.15 * rms(cont.lateral_error_m)


def test_25_substeps_agree_with_one_step():
    """Module docstring: exact ZOH + Simpson, so 500 Hz and 20 Hz integration agree.

    In closed loop the Simpson position error (~1e-6 m) feeds back through the preview:
    achieved over 40 s with 10 deg noise: position 1.5e-6 m, steer 2.9e-7 rad, yaw
    3.6e-8 rad; asserted 1e-5 m, 2e-6 rad, 5e-7 rad.
    """
    noisy = VirtualDriverParams(driver=DriverParams('G_I'),
                                noise=NoiseParams(rms_rad=np.deg2rad(10.0)))
    one = _run(noisy, seed=3, duration=40.0, road_length=1000.0, substeps=1)
    many = _run(noisy, seed=3, duration=40.0, road_length=1000.0, substeps=25)
    assert np.max(np.hypot(one.x_m - many.x_m, one.y_m - many.y_m)) < 1e-5
    assert np.max(np.abs(one.steer_wheel_angle_rad - many.steer_wheel_angle_rad)) < 2e-6
    assert np.max(np.abs(one.yaw_rad - many.yaw_rad)) < 5e-7
    assert np.max(np.abs(one.lateral_error_m - many.lateral_error_m)) < 1e-5


def test_result_shapes_and_consistency():
    r = _run(duration=5.0, road_length=300.0)
    n = 100
    assert r.time_s.shape == (n,) and r.preview_offsets_m.shape == (n, 81)
    assert_allclose(r.time_s, 0.05 * np.arange(n), rtol=1e-15)
    assert (r.x_m[0], r.y_m[0], r.yaw_rad[0]) == (0.0, 0.0, 0.0)
    assert r.speed_mps == 20.0 and r.sample_period_s == 0.05
    # the causal backward difference from a centred wheel, as the graph's driver publishes
    steer = r.steer_wheel_angle_rad
    assert_allclose(r.steer_wheel_rate_radps, np.diff(steer, prepend=0.0) / 0.05, rtol=1e-15)
    # noise-free G_I: the wheel angle is the controller output
    assert_allclose(r.steer_wheel_angle_rad, r.lqr_output_rad, rtol=0)
    # the vehicle moves 1 m per sample along the road
    assert_allclose(np.diff(r.s_m), 1.0, rtol=0.02)
    assert np.all(r.lane_width_m == 3.5) and not r.saturated.any()


def test_road_too_short_names_the_lengths():
    road = random_road(500.0, TABLE_4_1_ROAD, rng=np.random.default_rng(0))
    with pytest.raises(ConfigError, match=r'the road ends at S=500 m but a 30\.0 s run at '
                                          r'20\.0 m/s with 4\.0 s preview needs 680 m'):
        simulate_closed_loop(road, G_I, speed_mps=20.0, duration_s=30.0,
                             rng=np.random.default_rng(0))


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'nms_coupling': 'sampled'}, "unknown nms_coupling 'sampled'; valid: continuous, held"),
    ({'substeps': 0}, 'substeps must be an integer >= 1, got 0'),
    ({'substeps': 2.5}, 'substeps must be an integer >= 1'),
    ({'duration_s': 0.0}, 'duration_s must be > 0'),
    ({'noise_scale': 'rms'}, "unknown noise scaling 'rms'"),
])
def test_bad_options_are_rejected(kwargs, match):
    road = random_road(800.0, TABLE_4_1_ROAD, rng=np.random.default_rng(0))
    args = {'speed_mps': 20.0, 'duration_s': 5.0, 'rng': np.random.default_rng(0), **kwargs}
    with pytest.raises(ConfigError, match=match):
        simulate_closed_loop(road, G_I, **args)


def _synthetic_result() -> SimulationResult:
    n = 8
    z = np.zeros(n)
    steer = np.deg2rad(np.array([0.0, 10.0, -10.0, 20.0, 0.0, 0.0, 5.0, -5.0]))
    e = np.array([0.0, 0.5, 0.71, -0.72, 0.0, 0.2, -0.1, 0.69])
    return SimulationResult(
        time_s=0.05 * np.arange(n), x_m=z, y_m=z, yaw_rad=z, lateral_velocity_mps=z,
        yaw_rate_radps=z, speed_mps=20.0, steer_wheel_angle_rad=steer,
        steer_wheel_rate_radps=z, lqr_output_rad=steer, nms_input_rad=steer,
        noise_rad=np.deg2rad(np.full(n, 2.0)), preview_offsets_m=np.zeros((n, 3)), s_p0_m=z,
        s_m=z, lateral_error_m=e, heading_error_rad=np.deg2rad(np.linspace(-3.0, 4.0, n)),
        lane_width_m=np.full(n, 3.4), sample_period_s=0.05, saturated=np.zeros(n, bool))


def test_summarize_keys_and_units():
    """Degrees only in summaries (STYLE R6); buzzer when |e| > (W - W_v)/2 (section 2.1.6)."""
    r = _synthetic_result()
    s = summarize(r)
    assert set(s) == {'rms_steer_deg', 'p95_steer_deg', 'rms_lateral_error_m',
                      'p95_lateral_error_m', 'p95_heading_error_deg', 'buzzer_time_s',
                      'rms_noise_deg', 'duration_s', 'distance_m'}
    assert_allclose(s['rms_steer_deg'], np.sqrt((100 + 100 + 400 + 25 + 25) / 8), rtol=1e-12)
    assert_allclose(s['p95_steer_deg'], np.percentile([0, 10, 10, 20, 0, 0, 5, 5], 95),
                    rtol=1e-12)
    assert_allclose(s['rms_lateral_error_m'], np.sqrt(np.mean(r.lateral_error_m ** 2)))
    assert_allclose(s['p95_heading_error_deg'],
                    np.percentile(np.abs(np.linspace(-3.0, 4.0, 8)), 95), rtol=1e-12)
    # W = 3.4: margin 0.7 m, exceeded by 0.71 and -0.72 only
    assert_allclose(s['buzzer_time_s'], 2 * 0.05, rtol=1e-12)
    assert_allclose(s['rms_noise_deg'], 2.0, rtol=1e-12)
    # each sample holds until the next, the last for no time: 8 samples cover 7 T
    assert_allclose([s['duration_s'], s['distance_m']], [0.35, 7.0], rtol=1e-12)
    skipped = summarize(r, skip_s=0.2)
    assert_allclose(skipped['duration_s'], 0.15, rtol=1e-12)
    assert_allclose(skipped['rms_steer_deg'], np.sqrt((0 + 0 + 25 + 25) / 4), rtol=1e-12)
    # W_v = 2.8: margin 0.3 m, exceeded at samples 1, 2, 3 and 7; the last holds for no time
    assert_allclose(summarize(r, vehicle_width_m=2.8)['buzzer_time_s'], 3 * 0.05, rtol=1e-12)


def test_summarize_leaves_nothing_to_summarize_with_a_clear_error():
    with pytest.raises(ConfigError, match='no sample counts.*warm-up'):
        summarize(_synthetic_result(), skip_s=1.0)


def test_simulation_starts_on_the_spine_at_start_s():
    road = Road([0.0, 2000.0], [0.3, 0.3], 3.0, x0_m=10.0)
    r = simulate_closed_loop(road, G_I, speed_mps=20.0, duration_s=5.0,
                             rng=np.random.default_rng(0), start_s_m=100.0)
    assert_allclose([r.x_m[0], r.y_m[0], r.yaw_rad[0]],
                    [10.0 + 100.0 * np.cos(0.3), 100.0 * np.sin(0.3), 0.3], rtol=1e-14)
    # a straight road: nothing to steer for
    assert np.max(np.abs(r.steer_wheel_angle_rad)) < 1e-12
    assert np.max(np.abs(r.lateral_error_m)) < 1e-9
