# SPDX-License-Identifier: Apache-2.0
"""The path-error speed-choice driver (issue 14, items 2, 4 and 5; thesis 2.3, Fig. 2.16-2.18)."""

from __future__ import annotations

import functools
import json
from dataclasses import replace

import numpy as np
import pytest

from driver_sim.analysis.speed_choice import path_error_weights
from driver_sim.core.free_speed import simulate_free_speed
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.path_error_speed import (
    PathErrorChoiceParams,
    PathErrorExperience,
    choose_speed,
    cost_of_speed,
    fit_choice_weights,
)
from driver_sim.core.road_generators import CH2_RADII_M, chapter2_experiment, curve_180
from driver_sim.core.speed_control import TABLE_5_4_TYPICAL, FreeSpeedDriver, SpeedChoiceParams
from driver_sim.core.speed_curves import curve_observations
from driver_sim.errors import ConfigError, DriverSimWarning
from driver_sim.io.params_file import params_for, virtual_driver_from_mapping

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')


@functools.cache
def _typical() -> VirtualDriverParams:
    return virtual_driver_from_mapping(params_for('params/drivers/typical.yaml',
                                                  'virtual_driver'), source='typical')[0]


def _choice(**kw) -> SpeedChoiceParams:
    return SpeedChoiceParams(model='path_error', weight_schedule=TABLE_5_4_TYPICAL,
                             path_error=PathErrorChoiceParams(**kw))


# -- the decision (step 3) ------------------------------------------------------------------

def test_cost_strategy_finds_the_minimum_of_j_between_the_candidates():
    """rho = a U^2 and J = W1 rho / tol + W3 / U: U* = (W3 tol / (2 W1 a))^(1/3)."""
    a, tol, w3 = 1e-3, 0.6, 10.0
    grid = np.arange(5.0, 61.0)
    c = PathErrorChoiceParams(w_path_error=1.0, w_lateral_accel=0.0, w_time=w3)
    made = choose_speed(grid, a * grid ** 2, 0.01, 2.0 + 2 * tol, c)
    exact = (w3 * tol / (2.0 * a)) ** (1.0 / 3.0)
    assert made.speed_mps == pytest.approx(exact, abs=0.05)
    assert made.cost == pytest.approx(a * exact ** 2 / tol + w3 / exact, rel=1e-3)
    # lateral acceleration adds 2 W2 U |kappa| to the slope: a slower choice
    slower = choose_speed(grid, a * grid ** 2, 0.01, 2.0 + 2 * tol,
                          replace(c, w_lateral_accel=0.05))
    assert slower.speed_mps < made.speed_mps


def test_variable_risk_takes_the_fastest_speed_inside_the_lane():
    grid = np.arange(5.0, 61.0)
    rho = 0.02 * grid                     # crosses tol = 0.5 m at 25 m/s
    c = PathErrorChoiceParams(strategy='variable_risk')
    made = choose_speed(grid, rho, 0.01, 3.0, c)
    assert made.speed_mps == pytest.approx(25.0) and made.feasible
    # nothing fits: the slowest speed, said so (never a NaN speed)
    none = choose_speed(grid, rho + 5.0, 0.01, 3.0, c)
    assert none.speed_mps == 5.0 and not none.feasible
    # an unstable (infinite) prediction is never chosen
    rho_inf = np.where(grid > 20.0, np.inf, 0.0)
    assert choose_speed(grid, rho_inf, 0.01, 3.0, c).speed_mps == 20.0
    assert np.isinf(cost_of_speed(grid, rho_inf, 0.01, 0.5, PathErrorChoiceParams())[-1])


@pytest.mark.parametrize(('kw', 'names'), [
    ({'w_time': 0.0}, 'w_time'),
    ({'w_path_error': 0.0, 'w_lateral_accel': 0.0}, 'w_path_error'),
    ({'strategy': 'greedy'}, 'strategy'),
    ({'prior': 'psychic'}, 'prior'),
    ({'forgetting_factor': 0.0}, 'forgetting_factor'),
    ({'risk_percentile': 99.95}, r'risk_percentile must be in \[1, 99.9\]'),
    ({'min_speed_mps': 1.0}, 'min_speed_mps'),
    ({'prior_curves': float('nan')}, 'prior_curves'),
])
def test_weights_that_make_every_speed_equally_good_are_refused(kw, names):
    with pytest.raises(ConfigError, match=names):
        PathErrorChoiceParams(**kw)


def test_a_lane_no_wider_than_the_vehicle_is_refused_by_name():
    road = curve_180(94.0, 2.0, straight_in_m=200.0, straight_out_m=200.0)
    with pytest.raises(ConfigError, match='no wider than the 2.0 m vehicle'):
        FreeSpeedDriver(_typical(), _choice(), road)


# -- experience (steps 2 and 4, Figure 2.18) ------------------------------------------------

def test_experience_learns_a_surface_half_the_prior_and_forgets():
    """Achieved errors half what the prior says: without forgetting, 80 curves outweigh a
    prior of 5 and the surface comes down to half; forgetting (f = 0.9, a memory of about
    10 curves) keeps the prior's pull, so the surface stays between."""
    phi = np.array([1.0, 30.0 / 20.0, 100.0 / 129.0])
    ratio = {}
    for f in (1.0, 0.9):
        exp = PathErrorExperience(prior_curves=5.0, forgetting_factor=f)
        assert np.all(exp.correction() == 0.0)
        rng = np.random.default_rng(0)
        for _ in range(80):
            u, k = rng.uniform(15, 45), rng.uniform(1 / 262, 1 / 66)
            exp.learn(u, k, error_m=0.25, prior_error_m=0.5)
        ratio[f] = float(np.exp(phi @ exp.correction()))
        assert exp.weights[0] == pytest.approx(f ** 79) and exp.weights[-1] == 1.0
    assert ratio[1.0] == pytest.approx(0.5, rel=0.06)
    assert ratio[1.0] < ratio[0.9] < 0.7
    exp.learn(30.0, 0.01, error_m=0.0, prior_error_m=0.5)   # no error: nothing to learn
    assert exp.curves == 80


def test_experience_survives_a_file_and_a_bad_file_is_named(tmp_path):
    choice = PathErrorChoiceParams()
    exp = PathErrorExperience.for_choice(choice)
    exp.learn(30.0, 0.01, 0.3, 0.4)
    path = tmp_path / 'exp.json'
    exp.save(str(path))
    assert PathErrorExperience.load(str(path)) == exp
    assert not (tmp_path / 'exp.json.tmp').exists()
    # the driver's learning settings win over the file's; another prior is refused
    slow = replace(choice, prior_curves=3.0, forgetting_factor=0.5)
    again = PathErrorExperience.load(str(path), slow)
    assert (again.prior_curves, again.forgetting_factor, again.curves) == (3.0, 0.5, 1)
    with pytest.raises(ConfigError, match=r'learnt against another prior \(prior_scale 1.0'):
        PathErrorExperience.load(str(path), replace(choice, prior_scale=2.0))
    for bad in ({'prior_curves': 1.0}, {**exp.to_dict(), 'prior_curves': 'NaN',
                                        'weights': [7.0]}, [1, 2]):
        path.write_text(json.dumps(bad))
        with pytest.raises(ConfigError, match=f'{path}: '):
            PathErrorExperience.load(str(path))
    path.write_bytes(b'\x00\xff')
    with pytest.raises(ConfigError, match='cannot read the experience file'):
        PathErrorExperience.load(str(path))
    # a file that cannot be written fails at start-up, naming the key
    (tmp_path / 'afile').write_text('')
    with pytest.raises(ConfigError, match='speed_choice.experience_file .* cannot be written'):
        PathErrorExperience.open_file(str(tmp_path / 'afile' / 'exp.json'), choice)
    fresh = PathErrorExperience.open_file(str(tmp_path / 'new.json'), choice)
    assert fresh.curves == 0 and (tmp_path / 'new.json').exists()


# -- the driver (section 2.3 driven) --------------------------------------------------------

@functools.cache
def _three_curves():
    return chapter2_experiment(rng=np.random.default_rng(4), widths_m=(3.2,),
                               radii_m=(66.0, 129.0, 262.0), straight_m=300.0)


def test_a_pessimistic_driver_speeds_up_as_it_learns_its_error_and_never_leaves_the_cap():
    """Prior twice the analytic prediction: the driver expects more error than it makes;
    after each drive its surface is nearer what it achieves (Figure 2.18), so its choices
    move towards those of the driver whose prior is right, and the tight curve, where the
    pessimism cost most, is driven faster."""
    road = _three_curves()
    params = _typical()
    pess = _choice(prior_scale=2.0, prior_curves=2.0, forgetting_factor=0.9)
    exp = PathErrorExperience.for_choice(pess.path_error)
    drives = []
    for k in range(3):
        run = simulate_free_speed(road, params, pess, rng=np.random.default_rng(k),
                                  experience=exp)
        curves = curve_observations(road, run.s_m, run.speed_mps, run.lateral_error_m)
        drives.append(np.array([c.mean_speed_mps for c in curves]))
        assert np.all(np.isfinite(run.speed_mps)) and run.speed_mps.max() <= 60.0 + 0.5
        assert run.chosen_curve_speeds_mps.shape == (3,)
    assert exp.curves == 9
    assert drives[-1][0] > drives[0][0] + 2.0, drives          # R = 66 m
    right = FreeSpeedDriver(params, _choice(), road).chooser
    fresh = FreeSpeedDriver(params, pess, road).chooser
    learnt = FreeSpeedDriver(params, pess, road, experience=exp).chooser
    moved = 0
    for r, f, lt in zip(right.choices, fresh.choices, learnt.choices):
        if abs(f.speed_mps - r.speed_mps) > 1.0:
            assert abs(lt.speed_mps - r.speed_mps) < abs(f.speed_mps - r.speed_mps)
            moved += 1
    assert moved >= 1


def test_the_driver_holds_the_speed_it_chose_in_each_curve():
    road = _three_curves()
    run = simulate_free_speed(road, _typical(), _choice(), rng=np.random.default_rng(0))
    curves = curve_observations(road, run.s_m, run.speed_mps, run.lateral_error_m)
    np.testing.assert_allclose([c.mean_speed_mps for c in curves],
                               run.chosen_curve_speeds_mps, atol=1.0)


def test_weights_are_recovered_within_20_percent_from_a_virtual_driver():
    """Item 4: a virtual driver with known W2, W3 drives the chapter-2 radii at two widths;
    fitting its curve speeds with its own analytic prediction recovers the weights."""
    truth = {'w_lateral_accel': 0.05, 'w_time': 120.0}
    road = chapter2_experiment(rng=np.random.default_rng(9), widths_m=(2.8, 3.6),
                               radii_m=CH2_RADII_M, straight_m=250.0)
    sc = _choice(**truth)
    run = simulate_free_speed(road, _typical(), sc, rng=np.random.default_rng(1))
    curves = curve_observations(road, run.s_m, run.speed_mps, run.lateral_error_m)
    assert len(curves) == 10
    fit = path_error_weights(curves, _typical(), sc)
    assert fit.w_lateral_accel == pytest.approx(truth['w_lateral_accel'], rel=0.20)
    assert fit.w_time == pytest.approx(truth['w_time'], rel=0.20)
    assert 0.0 < fit.std_errors['w_time'] < fit.w_time
    assert fit.rms_speed_error_mps < 1.5


def test_fit_refuses_too_few_curves_and_speeds_off_the_grid():
    grid = np.arange(5.0, 61.0)
    rho = lambda u, k, w: 0.01 * u   # noqa: E731
    with pytest.raises(ConfigError, match='more than 2 curves'):
        fit_choice_weights([66.0, 94.0], [3.2, 3.2], [20.0, 25.0], rho, grid)
    with pytest.raises(ConfigError, match='outside the candidate speeds'):
        fit_choice_weights([66.0, 94.0, 129.0], [3.2] * 3, [20.0, 25.0, 70.0], rho, grid)


def test_section_5_5_width_schedule_sets_the_steering_weights_per_lane():
    """Section 5.5: q_y and q_theta change with width. Tighter lateral control on the narrow
    lane (q_y x 2) predicts less path error there; the factors are log-linear in width."""
    road = chapter2_experiment(rng=np.random.default_rng(0), widths_m=(2.4, 4.2),
                               radii_m=(129.0,), straight_m=300.0)
    plain = _choice()
    sched = replace(plain, width_schedule=((4.2, 0.5, 1.0), (2.4, 2.0, 1.0)))
    assert sched.width_schedule[0][0] == 2.4                      # sorted by width
    drv = FreeSpeedDriver(_typical(), sched, road)
    assert drv.width_factors(3.3) == pytest.approx((1.0, 1.0))    # the log-midpoint
    assert drv._design(20.0, 2.4).params.q_y == pytest.approx(2 * TABLE_5_4_TYPICAL[0][1])
    assert drv._design(20.0, 4.2).params.q_y == pytest.approx(0.5 * TABLE_5_4_TYPICAL[0][1])
    base = FreeSpeedDriver(_typical(), plain, road).chooser
    k = 1.0 / 129.0
    tight = drv.chooser.prior_error_m([30.0], k, 2.4)[0]
    assert tight < base.prior_error_m([30.0], k, 2.4)[0]
    assert drv.chooser.prior_error_m([30.0], k, 4.2)[0] > base.prior_error_m([30.0], k, 4.2)[0]
    run = simulate_free_speed(road, _typical(), sched, rng=np.random.default_rng(0))
    assert np.all(np.isfinite(run.speed_mps)) and run.chosen_curve_speeds_mps.size == 2
    assert drv.width_factors(12.0) == drv.width_factors(4.2)     # held beyond the rows
    with pytest.raises(ConfigError, match='weight_widths_m, weight_width_q_y_factor'):
        replace(plain, width_schedule=((3.0, -1.0, 1.0),))


def test_an_uninformed_prior_expects_the_same_error_everywhere_until_it_learns():
    road = _three_curves()
    drv = FreeSpeedDriver(_typical(), _choice(prior='uninformed', prior_error_m=0.4), road)
    ch = drv.chooser
    np.testing.assert_array_equal(ch.predicted_error_m([10.0, 30.0, 50.0], 1 / 66, 3.2), 0.4)
    # with the error flat, only W2 Gamma + W3 / U decide: U^3 = W3 / (2 W2 |kappa|)
    sc = ch.choice
    for choice, sec in zip(ch.choices, ch.sections):
        best = (sc.w_time * sec['radius_m'] / (2 * sc.w_lateral_accel)) ** (1 / 3)
        assert choice.speed_mps == pytest.approx(min(best, ch.speeds_mps[-1]), abs=0.1)
    ch.experience.learn(30.0, 1 / 66, error_m=0.8, prior_error_m=0.4)
    assert ch.predicted_error_m([30.0], 1 / 66, 3.2)[0] > 0.4


def test_a_compound_curve_keeps_each_arcs_speed():
    """Two arcs of one direction back to back (a tight one, then a wide one): each is
    driven at its own chosen speed, not the later one's."""
    from driver_sim.core.road import Road

    s = np.array([0.0, 300.0, 400.0, 700.0, 1000.0])
    k = np.array([0.0, 1 / 66.0, 1 / 262.0, 0.0])
    psi = np.concatenate([[0.0], np.cumsum(k * np.diff(s))])
    road = Road(s, psi, np.full(s.size, 3.2))
    run = simulate_free_speed(road, _typical(), _choice(), rng=np.random.default_rng(0))
    chosen = run.chosen_curve_speeds_mps
    assert chosen.size == 2 and chosen[1] > chosen[0] + 5.0
    curves = curve_observations(road, run.s_m, run.speed_mps, run.lateral_error_m)
    np.testing.assert_allclose([c.mean_speed_mps for c in curves], chosen, atol=1.5)


def test_a_road_whose_curves_are_no_arcs_is_refused_and_the_vehicle_width_is_used():
    from driver_sim.core.road_generators import random_road
    from driver_sim.core.vehicle_model import DEFAULT_VEHICLE

    with pytest.raises(ConfigError, match='use speed_choice.model regression'):
        FreeSpeedDriver(_typical(), _choice(), random_road(1500.0,
                                                          rng=np.random.default_rng(3)))
    road = curve_180(94.0, 2.4, straight_in_m=200.0, straight_out_m=200.0)
    wide = replace(DEFAULT_VEHICLE, vehicle_width_m=2.5)
    with pytest.raises(ConfigError, match='no wider than the 2.5 m vehicle'):
        FreeSpeedDriver(_typical(), _choice(), road, wide)
    narrow = replace(DEFAULT_VEHICLE, vehicle_width_m=1.6)
    assert FreeSpeedDriver(_typical(), _choice(), road, narrow).chooser.choices[0] \
        .tolerance_m == pytest.approx(0.4)
