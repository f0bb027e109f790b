# SPDX-License-Identifier: Apache-2.0
"""Tests of the one driver step shared by the simulations and the virtual driver node."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.driver_step import DriverStepper, steer_rate_radps
from driver_sim.core.free_speed import simulate_free_speed
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.nms import nms_lead_state_space
from driver_sim.core.noise import NoiseParams, driver_noise
from driver_sim.core.preview import preview_offsets
from driver_sim.core.road_generators import RandomRoadParams, curve_180, random_road, straight_road
from driver_sim.core.speed_control import TABLE_5_4_TYPICAL, SpeedChoiceParams
from driver_sim.core.vehicle_dynamics import VehicleIntegrator, initial_state
from driver_sim.errors import ConfigError, DriverSimWarning

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')

T = 0.05
ROAD = random_road(1200.0, RandomRoadParams(cutoff_cycles_per_m=0.05),
                   rng=np.random.default_rng(4))
NOISE = NoiseParams(rms_rad=np.deg2rad(5.0))


def _driver(model: str, **kw: object) -> VirtualDriverParams:
    return VirtualDriverParams(driver=DriverParams(model), loop_delay_s=0.2, noise=NOISE, **kw)


def _states(result) -> np.ndarray:
    speed = np.broadcast_to(np.asarray(result.speed_mps, dtype=float), result.time_s.shape)
    return np.column_stack([result.x_m, result.y_m, result.yaw_rad,
                            result.lateral_velocity_mps, result.yaw_rate_radps, speed])


def _assert_same_samples(samples, result) -> None:
    for name in ('steer_wheel_angle_rad', 'steer_wheel_rate_radps', 'lqr_output_rad',
                 'nms_input_rad', 'noise_rad', 's_p0_m', 'saturated', 'time_s'):
        assert_array_equal([getattr(s, name) for s in samples], getattr(result, name),
                           err_msg=name)
    assert_array_equal(np.array([s.preview_offsets_m for s in samples]),
                       result.preview_offsets_m)


@pytest.mark.parametrize('model', ['G_I', 'G_IV', 'G_VII'])
def test_the_recorded_states_through_a_stepper_give_exactly_the_closed_loop_run(model):
    """simulate_closed_loop (the graph's 'held' coupling) is this stepper and a plant: its
    own states replayed through a fresh stepper give its record to the bit."""
    params = _driver(model)
    run = simulate_closed_loop(ROAD, params, speed_mps=20.0, duration_s=20.0,
                               rng=np.random.default_rng(7), nms_coupling='held',
                               noise_scale='expected', start_s_m=5.0)
    noise = iter(driver_noise(run.time_s.size, NOISE, T, np.random.default_rng(7),
                              scale='expected'))
    stepper = DriverStepper(params, ROAD, speed_mps=20.0, noise_source=lambda: next(noise),
                            s_hint_m=5.0)
    samples = [stepper.step(t, x) for t, x in zip(run.time_s, _states(run), strict=True)]
    _assert_same_samples(samples, run)
    assert {s.design_speed_mps for s in samples} == {20.0}
    assert all(s.pedals is None and s.target_speed_mps is None for s in samples)


def test_with_the_nms_in_the_plant_the_step_reads_the_plant_nms_states():
    """nms_coupling='continuous' (eq. 3.37): the stepper hands the plant delta_nms and reads
    the NMS states back; an independent loop over stepper and plant is simulate_closed_loop."""
    params = _driver('G_VII')
    run = simulate_closed_loop(ROAD, params, speed_mps=20.0, duration_s=15.0,
                               rng=np.random.default_rng(3), nms_coupling='continuous',
                               substeps=5)
    noise = iter(driver_noise(run.time_s.size, NOISE, T, np.random.default_rng(3)))
    stepper = DriverStepper(params, ROAD, speed_mps=20.0, noise_source=lambda: next(noise),
                            nms_in_plant=True, s_hint_m=0.0)
    plant = VehicleIntegrator(step_s=T / 5, speed_mps=20.0,
                              steer_filter=nms_lead_state_space(params.driver.nms))
    state = initial_state(speed_mps=20.0, filter_states=plant.filter_states)
    samples = []
    for k in range(run.time_s.size):
        s = stepper.step(k * T, state, nms_state=state[6:8])
        samples.append(s)
        assert s.held_input_rad == s.nms_input_rad    # delta_nms, for the plant
        for _ in range(5):
            state = plant.step(state, s.held_input_rad, steer_offset=s.steer_offset_rad)
    _assert_same_samples(samples, run)
    with pytest.raises(ConfigError, match=r'nms_in_plant needs nms_state'):
        DriverStepper(params, ROAD, speed_mps=20.0, rng=np.random.default_rng(0),
                      nms_in_plant=True).step(0.0, initial_state(speed_mps=20.0))


def test_the_recorded_free_speed_states_give_exactly_the_free_speed_run():
    """Speed schedule, preview spacing U_d T, pedals and target are the stepper's too."""
    road = curve_180(94.0, 3.2, straight_in_m=250.0, straight_out_m=150.0)
    params = _driver('G_I')
    choice = SpeedChoiceParams(weight_schedule=TABLE_5_4_TYPICAL)
    run = simulate_free_speed(road, params, choice, rng=np.random.default_rng(5))
    stepper = DriverStepper(params, road, speed_choice=choice, rng=np.random.default_rng(5),
                            s_hint_m=float(road.s_m[0]))
    assert stepper.free_speed
    samples = [stepper.step(t, x) for t, x in zip(run.time_s, _states(run), strict=True)]
    _assert_same_samples(samples, run)
    assert_array_equal([s.design_speed_mps for s in samples], run.design_speed_mps)
    assert_array_equal([s.target_speed_mps for s in samples], run.target_speed_mps)
    assert_array_equal([s.pedals for s in samples],
                       np.column_stack([run.throttle_ratio, run.brake_ratio]))
    assert_array_equal([s.preview_spacing_m for s in samples], run.design_speed_mps * T)
    assert len(set(run.design_speed_mps)) > 5     # the schedule did re-design


def test_the_hint_follows_the_crossing_at_the_speed_driven():
    """S_p0 on a straight is x; the next search starts at S_p0 + U T with the *measured*
    U, while the preview points stay ``U_d T`` apart for the design speed."""
    road = straight_road(400.0, 3.5)
    stepper = DriverStepper(VirtualDriverParams(), road, speed_mps=20.0)
    assert stepper.s_hint_m is None                   # the first search is global
    for k, x in enumerate((10.0, 10.75, 11.5)):
        s = stepper.step(k * T, [x, 0.3, 0.01, 0.0, 0.0, 15.0])
        assert s.s_p0_m == pytest.approx(x + 0.3 * np.tan(0.01), abs=1e-9)
        assert stepper.s_hint_m == s.s_p0_m + 15.0 * T
        assert s.preview_spacing_m == 20.0 * T == s.design_speed_mps * T
        want = preview_offsets(road, x, 0.3, 0.01, speed_mps=20.0, sample_period_s=T,
                               preview_points=80)
        assert_allclose(s.preview_offsets_m, want.offsets_m, rtol=0, atol=1e-12)


def test_the_steer_rate_is_the_causal_backward_difference_from_a_centred_wheel():
    params = VirtualDriverParams(driver=DriverParams('G_I'))
    stepper = DriverStepper(params, ROAD, speed_mps=20.0)
    run = simulate_closed_loop(ROAD, params, speed_mps=20.0, duration_s=3.0,
                               rng=np.random.default_rng(0))
    samples = [stepper.step(t, x) for t, x in zip(run.time_s, _states(run), strict=True)]
    steer = np.array([s.steer_wheel_angle_rad for s in samples])
    assert steer[0] != 0.0
    assert samples[0].steer_wheel_rate_radps == steer[0] / T
    assert samples[7].steer_wheel_rate_radps == (steer[7] - steer[6]) / T
    assert_array_equal([s.steer_wheel_rate_radps for s in samples],
                       steer_rate_radps(steer, T))


def test_steer_rate_radps_closed_form():
    assert_allclose(steer_rate_radps([0.0, 1.0, 3.0, 3.0], 0.5), [0.0, 2.0, 4.0, 0.0])
    assert_allclose(steer_rate_radps([1.0, 1.5], 0.5, initial_rad=2.0), [-2.0, 1.0])
    with pytest.raises(ConfigError, match='sample_period_s must be > 0, got 0.0'):
        steer_rate_radps([0.0], 0.0)


def test_the_delay_line_lives_in_the_stepper():
    """A noise-free G_I with tau = 0.2 s: the output at k is the LQR output of k - 4."""
    params = VirtualDriverParams(driver=DriverParams('G_I'), loop_delay_s=0.2)
    stepper = DriverStepper(params, ROAD, speed_mps=20.0)
    x = initial_state(speed_mps=20.0)
    samples = [stepper.step(k * T, x + [0.0, 0.05 * k, 0.0, 0.0, 0.0, 0.0])
               for k in range(10)]
    u = [s.lqr_output_rad for s in samples]
    steer = [s.steer_wheel_angle_rad for s in samples]
    assert steer[:4] == [0.0] * 4 and steer[4:] == u[:6] and len(set(u)) == 10


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({}, 'needs exactly one of speed_mps'),
    ({'speed_mps': 20.0, 'speed_choice': SpeedChoiceParams()}, 'needs exactly one of'),
    ({'speed_mps': 0.0}, 'speed_mps must be > 0, got 0.0'),
])
def test_a_stepper_needs_one_speed_rule(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        DriverStepper(VirtualDriverParams(), ROAD, **kwargs)


def test_bad_states_are_refused_with_the_layout():
    stepper = DriverStepper(VirtualDriverParams(), ROAD, speed_mps=20.0)
    with pytest.raises(ConfigError, match=r'state must be \[x_m, y_m, yaw_rad'):
        stepper.step(0.0, [0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match='time_s must be finite'):
        stepper.step(float('nan'), initial_state(speed_mps=20.0))
    with pytest.raises(ConfigError, match='driver inputs must be finite'):
        stepper.step(0.0, [float('nan'), 0.0, 0.0, 0.0, 0.0, 20.0])
