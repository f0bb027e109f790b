# SPDX-License-Identifier: Apache-2.0
"""The parameter schema is read off the dataclasses: defaults, units, ranges, one loader."""

from __future__ import annotations

import dataclasses

import pytest

from driver_sim.can.bridge import BridgeParams
from driver_sim.can.device import DeviceParams
from driver_sim.can.emulator import ColumnParams, HandParams
from driver_sim.can.link import BusConfig
from driver_sim.can.torque_limiter import TorqueLimits
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.param_meta import param_meta
from driver_sim.core.path_error_speed import PathErrorChoiceParams
from driver_sim.core.speed_control import SpeedChoiceParams
from driver_sim.core.vehicle_model import VehicleParams
from driver_sim.errors import ConfigError
from driver_sim.io.param_schema import (
    DRIVER,
    GROUPS,
    ROAD,
    SPEED_CHOICE,
    VEHICLE,
    DriverSetup,
)
from driver_sim.io.params_file import driver_setup_from_mapping
from driver_sim.io.road_spec import RoadSpec
from driver_sim.nodes.can_params import BRIDGE, BUS, CAN_GROUPS, DEVICE, EMULATOR

#: Fields that are no file key: nested dataclasses, or set only in code.
NOT_KEYS = {(VirtualDriverParams, 'driver'), (VirtualDriverParams, 'noise'),
            (BridgeParams, 'limits'), (NoiseParams, 'pole_freq_hz'),
            (NoiseParams, 'zero_freq_hz'), (SpeedChoiceParams, 'coefficients'),
            (SpeedChoiceParams, 'weight_schedule'), (SpeedChoiceParams, 'stability_margin'),
            (SpeedChoiceParams, 'path_error'), (SpeedChoiceParams, 'width_schedule'),
            (DriverSetup, 'params')}
DATACLASSES = (DriverParams, VirtualDriverParams, NoiseParams, SpeedChoiceParams,
               PathErrorChoiceParams, VehicleParams,
               BusConfig, BridgeParams, TorqueLimits, DeviceParams, ColumnParams, HandParams,
               DriverSetup, RoadSpec)


@pytest.mark.parametrize('cls', DATACLASSES, ids=lambda c: c.__name__)
def test_every_parameter_field_carries_unit_doc_and_a_range_holding_its_default(cls):
    for f in dataclasses.fields(cls):
        if (cls, f.name) in NOT_KEYS:
            continue
        meta = param_meta(f)
        assert meta is not None, f'{cls.__name__}.{f.name} has no param() metadata'
        assert meta.doc, f.name
        if meta.range is not None and f.default not in (None, dataclasses.MISSING):
            assert meta.range[0] <= f.default <= meta.range[1], f.name
        if meta.choices and f.default is not None:
            assert f.default in meta.choices, f.name


def test_every_group_takes_its_defaults_from_the_dataclasses():
    assert VEHICLE.load({}, source='-') == VehicleParams()
    assert ROAD.load({}, source='-') == RoadSpec()
    assert BUS.load({}, source='-') == BusConfig()
    assert BRIDGE.load({}, source='-') == BridgeParams()
    assert DEVICE.load({}, source='-') == DeviceParams()
    emulator = EMULATOR.load({}, source='-')
    assert (emulator.column, emulator.hand) == (ColumnParams(), HandParams())
    assert SPEED_CHOICE.load({'enabled': True}, source='-') == SpeedChoiceParams()
    assert SPEED_CHOICE.load({}, source='-') is None


def test_a_driver_file_omitting_optional_keys_gets_the_dataclass_defaults():
    setup = driver_setup_from_mapping({'model': 'G_IV', 'q_y': 0.1, 'q_theta': 9.0},
                                      source='d.yaml')
    assert setup == DriverSetup(VirtualDriverParams(driver=DriverParams('G_IV', 0.1, 9.0)))
    assert setup.params.loop_delay_s == 0.0       # the one default (VirtualDriverParams)
    assert (setup.seed, setup.design_speed_mps) == (0, 0.0)


def test_a_required_key_has_no_default_and_is_said_so():
    for name in ('model', 'q_y', 'q_theta'):
        assert DRIVER[name].required and DRIVER[name].description.endswith('required')
    assert not DRIVER['loop_delay_s'].required


@pytest.mark.parametrize('group, key, value, message', [
    (DRIVER, 'sample_period_s', 0.7, r'sample_period_s must be in \[0.001, 0.5\] \[s\], '
                                     'got 0.7'),
    (DRIVER, 'noise_colour', 'pink', 'noise_colour must be one of white, M'),
    (VEHICLE, 'mass_kg', 5.0, r'mass_kg must be in \[10, 100000\] \[kg\]'),
    (BRIDGE, 'max_torque_nm', 5000.0, r'max_torque_nm must be in \[0.01, 1000\]'),
    (EMULATOR, 'hand_mode', 'feet', 'hand_mode must be one of none, torque, angle, track'),
    (BUS, 'send_retries', -1, r'send_retries must be in \[0, 100\]'),
])
def test_a_value_outside_its_range_or_choices_is_refused_offline_as_in_the_graph(
        group, key, value, message):
    base = {'model': 'G_I', 'q_y': 0.1, 'q_theta': 1.0} if group is DRIVER else {}
    with pytest.raises(ConfigError, match=message):
        group.load({**base, key: value}, source='f.yaml')


def test_descriptions_name_the_unit_and_the_range():
    p = DRIVER['sample_period_s']
    assert p.description == ('T of the discrete LQR (section 3.4.1) [s]; in [0.001, 0.5]')
    for group in (*GROUPS.values(), *CAN_GROUPS.values()):
        for p in group.params:
            assert p.meta.unit == '' or f'[{p.meta.unit}]' in p.description
