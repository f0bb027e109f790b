# SPDX-License-Identifier: Apache-2.0
"""Tests of the virtual speed choice and free-speed drive (chapter 2, App. B, Table 5.4)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.driver_model import DriverParams
from driver_sim.core.free_speed import simulate_free_speed
from driver_sim.core.longitudinal_model import longitudinal_accel_mps2
from driver_sim.core.lqr_driver import LqrPreviewDriver, VirtualDriverParams
from driver_sim.core.lqr_preview import driver_gains
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import chapter2_experiment, curve_180, straight_road
from driver_sim.core.speed_control import (
    TABLE_5_4_TYPICAL,
    FreeSpeedDriver,
    SpeedChoiceParams,
    SpeedProfile,
    pedal_command,
    scheduled_weights,
)
from driver_sim.core.speed_curves import constant_radius_sections, curve_observations
from driver_sim.core.speed_models import fit_speed_model, surface_speed_mps
from driver_sim.core.stability import closed_loop_stability
from driver_sim.core.vehicle_model import TABLE_A61_VEHICLE
from driver_sim.errors import ConfigError, DriverSimWarning

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')

#: The typical driver of Table 5.4 (G_I, 20 m/s weights) with the G_I delay of Table 5.3.
TYPICAL = VirtualDriverParams(driver=DriverParams('G_I', q_y=0.140, q_theta=19.4),
                              loop_delay_s=0.2)


def test_scheduled_weights_pass_through_table_5_4() -> None:
    assert scheduled_weights(20.0, TABLE_5_4_TYPICAL) == pytest.approx((0.140, 19.4))
    assert scheduled_weights(40.0, TABLE_5_4_TYPICAL) == pytest.approx((0.0809, 16.8))
    # log-linear: the geometric mean half way
    assert_allclose(scheduled_weights(30.0, TABLE_5_4_TYPICAL),
                    (np.sqrt(0.140 * 0.0809), np.sqrt(19.4 * 16.8)))
    assert scheduled_weights(55.0, ((30.0, 0.1, 10.0),)) == (0.1, 10.0)


def test_fixed_20_mps_weights_lose_stability_at_speed_and_the_schedule_keeps_it() -> None:
    # why the free-speed driver schedules its weights (module docstring)
    fixed = driver_gains(TYPICAL.driver, 55.0)
    assert not closed_loop_stability(fixed, loop_delay_steps=4).stable
    q_y, q_theta = scheduled_weights(60.0, TABLE_5_4_TYPICAL)
    sched = driver_gains(TYPICAL.driver.replace(q_y=q_y, q_theta=q_theta), 60.0)
    assert closed_loop_stability(sched, loop_delay_steps=4).stable


def test_profile_brakes_before_a_curve_at_the_planned_deceleration() -> None:
    params = SpeedChoiceParams(decel_mps2=3.0)
    road = curve_180(66.0, 2.4, straight_in_m=600.0, straight_out_m=300.0)
    prof = SpeedProfile.for_road(road, params)
    u_cc = float(surface_speed_mps(66.0, 2.4))
    straight = float(surface_speed_mps(np.inf, 2.4))           # eq. 2.3 at C = 0
    assert_allclose(prof.allowed_mps[0], min(straight, params.max_speed_mps))
    sec = constant_radius_sections(road)[0]
    inside = (prof.s_m >= sec['s_start_m'] + 1) & (prof.s_m < sec['s_end_m'] - 1)
    assert_allclose(prof.target_mps[inside], u_cc, rtol=1e-9)
    # U^2 falls by at most 2 a ds per metre, and does so where the braking is needed
    du2 = np.diff(prof.target_mps ** 2)
    assert du2.min() >= -2 * 3.0 * 1.0 - 1e-9
    assert np.sum(np.isclose(du2, -6.0)) > 100
    assert np.all(prof.target_mps <= prof.allowed_mps + 1e-12)


def test_pedals_invert_eq_b_1() -> None:
    params = SpeedChoiceParams(lookahead_s=0.0, time_constant_s=2.0, max_speed_mps=40.0)
    prof = SpeedProfile.for_road(straight_road(2000.0, 4.2), params)
    # at the target the pedals hold the speed: drive force balances drag and rolling
    thr, brk = pedal_command(40.0, 100.0, prof, params)
    assert brk == 0.0 and 0.0 < thr < 1.0
    assert longitudinal_accel_mps2(40.0, thr - brk) == pytest.approx(0.0, abs=1e-9)
    # 2 m/s slow with tau = 2 s: 1 m/s^2 demanded, and delivered
    thr, brk = pedal_command(38.0, 100.0, prof, params)
    assert longitudinal_accel_mps2(38.0, thr - brk) == pytest.approx(1.0, abs=1e-9)
    # far too fast: full brake, never both pedals
    assert pedal_command(62.0, 100.0, prof, SpeedChoiceParams(max_speed_mps=20.0,
                                                              time_constant_s=0.1)) == (0.0, 1.0)


def test_retune_keeps_the_delay_line() -> None:
    drv = LqrPreviewDriver(TYPICAL, 20.0)
    y_p = np.linspace(0.0, 1.0, TYPICAL.driver.preview_points + 1)
    first = [drv.steer(0.0, 0.0, y_p).lqr_output_rad for _ in range(4)]
    drv.retune(30.0)
    out = [drv.steer(0.0, 0.0, y_p).steer_wheel_angle_rad for _ in range(4)]
    assert_allclose(out, first)                     # the 0.2 s of commands already issued
    assert_allclose(drv.gains.preview_gains, driver_gains(TYPICAL.driver, 30.0).preview_gains)


def test_free_speed_driver_designs_per_band_with_hysteresis() -> None:
    road = straight_road(500.0, 3.2)
    drv = FreeSpeedDriver(TYPICAL, SpeedChoiceParams(weight_schedule=TABLE_5_4_TYPICAL), road)
    assert drv.schedule(20.2) == 20.0
    assert drv.schedule(20.55) == 20.0 and drv.redesigns == 0    # inside 0.6 of a band
    assert drv.schedule(20.65) == 21.0 and drv.redesigns == 1
    assert drv.schedule(20.45) == 21.0 and drv.schedule(20.35) == 20.0   # and back
    with pytest.raises(ConfigError, match='call schedule'):
        FreeSpeedDriver(TYPICAL, SpeedChoiceParams(), road).steer(0.0, 0.0, [0.0] * 81)


def test_free_speed_chapter_2_drive_chooses_the_table_2_1_speeds() -> None:
    # The 25-curve experiment of section 2.1.7 driven by the typical driver with its noise
    # (7.24 deg, Table 5.4) and the Table 2.1 speed choice: each curve's mu(U_cc) is within
    # 1 m/s of eq. 2.3 (or of the straight cap), the drive stays on the road to within a
    # metre, and the Table 2.1 surface refitted to the drive has r^2 > 0.99.
    road = chapter2_experiment(rng=np.random.default_rng(2006))
    noisy = VirtualDriverParams(driver=TYPICAL.driver, loop_delay_s=0.2,
                                noise=NoiseParams(rms_rad=np.deg2rad(7.24)))
    params = SpeedChoiceParams(weight_schedule=TABLE_5_4_TYPICAL)
    res = simulate_free_speed(road, noisy, params, rng=np.random.default_rng(1))
    assert res.s_m[-1] > road.s_m[-1] - 60.0           # drove to the end
    obs = curve_observations(road, res.s_m, res.speed_mps, res.lateral_error_m,
                                yaw_rate_radps=res.yaw_rate_radps)
    assert len(obs) == 25
    for o in obs:
        want = min(float(surface_speed_mps(o.radius_m, o.width_m)), params.max_speed_mps)
        assert o.mean_speed_mps == pytest.approx(want, abs=1.0), (o.radius_m, o.width_m)
        assert_allclose(o.lateral_accel_mps2, o.mean_speed_mps ** 2 / o.radius_m, rtol=0.1)
    assert np.max(np.abs(res.lateral_error_m)) < 1.5 + (road.width_m.max() - 2.0) / 2
    assert fit_speed_model(obs, 'surface')[0].r2 > 0.99
    assert np.all((res.throttle_ratio == 0.0) | (res.brake_ratio == 0.0))
    assert res.brake_ratio.max() > 0.0 and res.throttle_ratio.max() > 0.5
    assert set(np.unique(res.design_speed_mps)) <= set(np.arange(5.0, 61.0))


def test_free_speed_bad_input() -> None:
    road = straight_road(500.0, 3.2)
    nms = VirtualDriverParams(driver=DriverParams('G_V', q_y=0.05, q_theta=5.0))
    with pytest.raises(ConfigError, match='G_V has an NMS'):
        simulate_free_speed(road, nms, SpeedChoiceParams(), rng=np.random.default_rng(0))
    with pytest.raises(ConfigError, match='initial_speed_mps must be > 0'):
        simulate_free_speed(road, TYPICAL, SpeedChoiceParams(), rng=np.random.default_rng(0),
                            initial_speed_mps=-1.0)
    with pytest.raises(ConfigError, match='lack d4_mps'):
        SpeedChoiceParams(coefficients={'a4_mps': 1.0, 'b4_m2ps': 1.0, 'c4_1ps': 1.0})
    with pytest.raises(ConfigError, match=r'weight_schedule rows must be \(speed_mps, q_y'):
        SpeedChoiceParams(weight_schedule=((20.0, -0.1, 5.0),))
    with pytest.raises(ConfigError, match='decel_mps2 must be > 0'):
        SpeedChoiceParams(decel_mps2=0.0)


def test_speed_is_capped_where_the_steering_loop_would_lose_stability() -> None:
    # On the neutral-steer vehicle of Table A.6.1 (chapter 2) the scheduled typical driver
    # with 0.2 s delay is unstable at 45 m/s; the free-speed driver caps its target below
    # the first unstable band and, so capped, stays on the road.
    a61 = TABLE_A61_VEHICLE
    params = SpeedChoiceParams(weight_schedule=TABLE_5_4_TYPICAL)
    road = chapter2_experiment(rng=np.random.default_rng(5), widths_m=(4.2,),
                               radii_m=(66.0, 262.0))
    drv = FreeSpeedDriver(TYPICAL, params, road, a61)
    assert 30.0 <= drv.stable_speed_mps < 45.0
    q_y, q_theta = scheduled_weights(drv.stable_speed_mps + 1.0, TABLE_5_4_TYPICAL)
    above = driver_gains(TYPICAL.driver.replace(q_y=q_y, q_theta=q_theta),
                         drv.stable_speed_mps + 1.0, a61)
    assert closed_loop_stability(above, loop_delay_steps=4,
                                 vehicle=a61).spectral_radius >= 0.99
    assert drv.profile.target_mps.max() == pytest.approx(drv.stable_speed_mps)
    # the A.6.2 vehicle needs no cap up to 60 m/s
    assert FreeSpeedDriver(TYPICAL, params, road).stable_speed_mps == params.max_speed_mps
    res = simulate_free_speed(road, TYPICAL, params, rng=np.random.default_rng(0), vehicle=a61)
    assert res.speed_mps.max() < drv.stable_speed_mps + 1.0
    assert np.max(np.abs(res.lateral_error_m)) < 1.1       # (4.2 - 2) / 2
