# SPDX-License-Identifier: Apache-2.0
"""The chapter-2 speed-choice analysis as a library call: bags -> curves -> fits."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.analysis.speed_choice import analyse_speed_choice
from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.road_generators import curve_180
from driver_sim.core.speed_models import SPEED_MODELS, TABLE_2_1, surface_speed_mps
from driver_sim.errors import ConfigError, DriverSimWarning
from driver_sim.io.simulation_file import write_simulation_bag

DRIVER = VirtualDriverParams(DriverParams('G_I', q_y=0.140, q_theta=19.4))
#: Three radii x two widths: enough curves for the 4-coefficient surface of eq. 2.3.
CURVES = [(r, w) for r in (66.0, 129.0, 262.0) for w in (2.4, 3.5)]


def _drive(path, radius_m: float, width_m: float, speed_mps: float):
    """One fixed-speed drive through a 180-degree curve, bagged in the recorder's format."""
    road = curve_180(radius_m, width_m, straight_out_m=speed_mps * 4.0 + 60.0)
    duration_s = (road.length_m - speed_mps * 4.0 - 20.0) / speed_mps
    result = simulate_closed_loop(road, DRIVER, speed_mps=speed_mps, duration_s=duration_s,
                                  rng=np.random.default_rng(0))
    return write_simulation_bag(result, road, DRIVER, path, warmup_s=0.0)


@pytest.fixture(scope='module')
def surface_bags(tmp_path_factory):
    """Six curves, each driven at the speed the Table 2.1 surface gives it, one bag each."""
    root = tmp_path_factory.mktemp('speed_choice')
    bags = {}
    for i, (r, w) in enumerate(CURVES):
        u = float(surface_speed_mps(r, w))
        bags[(r, w)] = _drive(root / 'session' / f'trial_{i:02d}', r, w, u)
    return root, bags


def test_a_directory_of_bags_gives_one_curve_per_bag_at_its_radius_width_and_speed(
        surface_bags):
    root, bags = surface_bags
    result = analyse_speed_choice([root])          # found below the directory
    assert len(result.curves) == len(CURVES)
    assert set(result.curve_bags) == set(bags.values())
    for bag, c in zip(result.curve_bags, result.curves):
        r, w = next(k for k, v in bags.items() if v == bag)
        assert c.radius_m == pytest.approx(r) and c.width_m == pytest.approx(w)
        assert c.mean_speed_mps == pytest.approx(float(surface_speed_mps(r, w)), rel=1e-9)
        assert c.lateral_error_m.size > 10
    assert list(result.fits) == list(SPEED_MODELS)  # every model by default


def test_the_surface_fitted_to_the_bags_is_the_surface_that_chose_their_speeds(surface_bags):
    root, _ = surface_bags
    result = analyse_speed_choice([root], models=['surface', 'de_fazio'])
    assert list(result.fits) == ['surface', 'de_fazio']
    (fit,) = result.fits['surface']
    assert fit.n_curves == len(CURVES) and fit.group == 'all'
    for name, value in TABLE_2_1.items():
        assert fit.coefficients[name] == pytest.approx(value, rel=1e-6), name
    assert fit.r2 == pytest.approx(1.0, abs=1e-9)
    assert fit.rms_speed_error_mps < 1e-6
    assert result.fits['de_fazio'] == []            # two widths per radius; eq. 1.9 needs 3
    # six curves with lateral errors: the path-error hypothesis is evaluated (Table 2.10)
    assert result.risk_percentiles is not None and result.prediction_errors is not None
    assert set(result.risk_percentiles) == {2.4, 3.5}
    assert all(0.0 <= v <= 100.0 for v in result.risk_percentiles.values())
    surface = result.prediction_errors['surface']
    assert surface['n_curves'] == len(CURVES)
    assert_allclose([surface['mean_mps'], surface['std_mps']], 0.0, atol=1e-6)


def test_fewer_curves_than_the_path_error_needs_leave_it_out(surface_bags):
    _, bags = surface_bags
    result = analyse_speed_choice([bags[(66.0, 2.4)], bags[(262.0, 3.5)]])
    assert len(result.curves) == 2
    assert result.risk_percentiles is None and result.prediction_errors is None
    assert result.fits['surface'] == []             # 2 curves < the 5 eq. 2.3 needs


def test_curves_all_at_one_speed_are_flagged_as_fixed_speed_trials(tmp_path):
    bags = [_drive(tmp_path / f'w{w}', 66.0, w, 20.0) for w in (2.4, 3.5)]
    with pytest.warns(DriverSimWarning, match='every curve was driven at 20.0 m/s'):
        result = analyse_speed_choice(bags, models=['surface'])
    assert len(result.curves) == 2


def test_unknown_models_are_named_with_the_valid_ones_before_any_bag_is_read(tmp_path):
    with pytest.raises(ConfigError, match=r'unknown speed-choice model\(s\) taragin, x; '
                                          r'valid: surface, surface_no_interaction'):
        analyse_speed_choice([tmp_path / 'missing'], models=['surface', 'taragin', 'x'])


def test_missing_paths_and_directories_without_bags_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match='does not exist'):
        analyse_speed_choice([tmp_path / 'missing'])
    (tmp_path / 'empty').mkdir()
    with pytest.raises(ConfigError, match='holds no bags'):
        analyse_speed_choice([tmp_path / 'empty'])
