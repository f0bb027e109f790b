# SPDX-License-Identifier: Apache-2.0
"""Parameter files: the shipped ones load; bad ones fail naming the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from driver_sim.core.vehicle_model import TABLE_A61_VEHICLE, TABLE_A62_VEHICLE
from driver_sim.errors import ConfigError
from driver_sim.io.params_file import (
    driver_mapping,
    params_for,
    vehicle_from_mapping,
    virtual_driver_from_mapping,
)

PARAMS = Path(__file__).resolve().parents[2] / 'params'


def test_shipped_vehicle_files_are_tables_a6_1_and_a6_2():
    assert vehicle_from_mapping(params_for(PARAMS / 'vehicle.yaml'), source='v') == \
        TABLE_A62_VEHICLE
    assert vehicle_from_mapping(params_for(PARAMS / 'vehicle_table_a61.yaml'), source='v') \
        == TABLE_A61_VEHICLE


@pytest.mark.parametrize('name, model, q_y, q_theta', [
    ('typical', 'G_I', 0.14, 19.4),      # Table 5.4, subjects 2-5, 20 m/s
    ('novice', 'G_II', 0.0546, 8.48),    # Table 5.4, subject 1, 20 m/s
    ('validation', 'G_I', 0.05, 5.0),    # Table 4.1
])
def test_shipped_driver_presets_are_the_thesis_drivers(name, model, q_y, q_theta):
    p, extra = virtual_driver_from_mapping(params_for(PARAMS / 'drivers' / f'{name}.yaml'),
                                           source=name)
    assert (p.driver.model, p.driver.q_y, p.driver.q_theta) == (model, q_y, q_theta)
    assert p.loop_delay_s == 0.2          # Table 5.3
    back, _ = virtual_driver_from_mapping(driver_mapping(p, seed=extra['seed']), source='x')
    assert back == p


def test_missing_vehicle_key_is_named():
    m = params_for(PARAMS / 'vehicle.yaml')
    del m['yaw_inertia_kgm2']
    with pytest.raises(ConfigError, match='missing key.s. yaw_inertia_kgm2'):
        vehicle_from_mapping(m, source='params/vehicle.yaml')


def test_integer_for_a_float_says_to_add_the_decimal_point():
    m = params_for(PARAMS / 'vehicle.yaml')
    m['mass_kg'] = 1673
    with pytest.raises(ConfigError, match=r'mass_kg must be a float, got 1673; write 1673\.0'):
        vehicle_from_mapping(m, source='params/vehicle.yaml')


def test_unknown_key_lists_the_valid_ones():
    with pytest.raises(ConfigError, match=r'unknown key\(s\) q_z; valid keys: model, q_y'):
        virtual_driver_from_mapping({'model': 'G_I', 'q_y': 0.1, 'q_theta': 1.0,
                                     'q_z': 1.0}, source='d.yaml')


def test_missing_driver_weight_is_named():
    with pytest.raises(ConfigError, match=r'missing key\(s\) q_theta'):
        virtual_driver_from_mapping({'model': 'G_I', 'q_y': 0.1}, source='d.yaml')


def test_bad_file_layout(tmp_path):
    p = tmp_path / 'x.yaml'
    p.write_text('mass_kg: 1.0\n')
    with pytest.raises(ConfigError, match='needs a ros__parameters'):
        params_for(p)


def test_shipped_speed_choice_is_table_2_1_with_the_table_5_4_schedule():
    from driver_sim.core.speed_control import TABLE_5_4_TYPICAL
    from driver_sim.core.speed_models import TABLE_2_1
    from driver_sim.io.params_file import speed_choice_from_mapping

    raw = params_for(PARAMS / 'drivers' / 'speed_choice_table_2_1.yaml')['speed_choice']
    sc = speed_choice_from_mapping(raw, source='sc')
    assert sc.coefficients == TABLE_2_1
    assert sc.weight_schedule == TABLE_5_4_TYPICAL
    assert speed_choice_from_mapping({**raw, 'enabled': False}, source='sc') is None
    assert speed_choice_from_mapping(None, source='sc') is None


@pytest.mark.parametrize('change, message', [
    ({'weight_q_y': [0.14, 1]}, r'speed_choice.weight_q_y must be a list of floats, got '
                                r'\[0.14, 1\]'),
    ({'weight_q_y': [0.14]}, 'must have one length, got \\[2, 1, 2\\]'),
    ({'decel_mps2': 3}, 'speed_choice.decel_mps2 must be a float, got 3; write 3.0'),
    ({'brake_g': 0.3}, r'unknown key\(s\) brake_g; valid keys: enabled, a4_mps'),
])
def test_bad_speed_choice_names_the_key(change, message):
    from driver_sim.io.params_file import speed_choice_from_mapping

    raw = params_for(PARAMS / 'drivers' / 'speed_choice_table_2_1.yaml')['speed_choice']
    with pytest.raises(ConfigError, match=message):
        speed_choice_from_mapping({**raw, **change}, source='sc.yaml')
