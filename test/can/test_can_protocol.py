# SPDX-License-Identifier: Apache-2.0
"""The DBC + role mapping: round trips, conversions, refused frames, bad mappings."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from numpy.testing import assert_allclose

from driver_sim.can.protocol import CanProtocol, default_mapping_path, load_protocol
from driver_sim.errors import ConfigError

REPO = Path(__file__).resolve().parents[2]
MAPPING = REPO / 'params' / 'can' / 'sim_wheel.yaml'
DEG = math.pi / 180.0


@pytest.fixture(scope='module')
def proto() -> CanProtocol:
    return load_protocol(MAPPING)


def _mapping(tmp_path: Path, edit) -> Path:
    doc = yaml.safe_load(MAPPING.read_text())
    doc['dbc'] = str(MAPPING.parent / doc['dbc'])
    edit(doc)
    path = tmp_path / 'mapping.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def test_shipped_mapping_is_found_and_valid(proto):
    assert default_mapping_path().name == 'sim_wheel.yaml'
    assert set(proto.groups) == {'wheel', 'pedals', 'status', 'torque'}
    assert proto.cycle_time_s('wheel') == pytest.approx(0.002)
    assert proto.cycle_time_s('status') == pytest.approx(0.1)
    assert proto.counter_modulo('wheel') == 256
    assert proto.role_range('torque', 'torque') == pytest.approx((-20.0, 20.0))


@pytest.mark.parametrize(('group', 'values', 'atol'), [
    ('wheel', {'angle': 1.2345, 'rate': -2.5, 'motor_torque': 0.75}, 1e-3 * DEG),
    ('pedals', {'throttle': 0.4, 'brake': 0.125}, 1e-3),
    ('status', {'status': 2.0, 'enabled': 1.0}, 0.0),
    ('torque', {'torque': -3.21, 'enable': 1.0}, 1e-3),
])
def test_encode_decode_round_trip_in_si_units(proto, group, values, atol):
    msg = proto.encode(group, values, counter=300)
    d = proto.decode(msg.arbitration_id, msg.data)
    assert d.ok and d.group == group and d.counter == 300 % 256
    for role, v in values.items():
        assert_allclose(d.values[role], v, atol=max(atol, 0.05 * DEG if role == 'rate' else 0))


def test_wheel_angle_is_sent_in_degrees_on_the_wire(proto):
    msg = proto.encode('wheel', {'angle': math.pi / 2})
    raw = proto.database.decode_message(msg.arbitration_id, msg.data)
    assert raw['WheelAngle'] == pytest.approx(90.0, abs=1e-3)


def test_sign_scale_and_offset_adapt_a_device_without_code(tmp_path):
    def edit(doc):
        doc['frames']['wheel']['roles']['angle'] = {'signal': 'WheelAngle', 'scale': DEG,
                                                    'sign': -1.0, 'offset': 0.1}
    p = load_protocol(_mapping(tmp_path, edit))
    data = p.database.get_message_by_name('WHEEL_STATE').encode(
        {'WheelAngle': 30.0, 'WheelRate': 0.0, 'MotorTorque': 0.0, 'Counter': 0})
    d = p.decode(0x100, data)
    assert d.values['angle'] == pytest.approx(-30.0 * DEG + 0.1)
    back = p.decode(0x100, p.encode('wheel', {'angle': d.values['angle']}).data)
    assert back.values['angle'] == pytest.approx(d.values['angle'], abs=1e-6)


def test_unknown_id_wrong_length_and_out_of_range_are_refused(proto):
    good = proto.encode('wheel', {'angle': 0.1}).data
    assert proto.decode(0x123, good).error == 'unknown_id'
    assert proto.decode(0x100, good, is_extended_id=True).error == 'unknown_id'
    short = proto.decode(0x100, good[:5])
    assert short.error == 'wrong_length' and '5 bytes' in short.detail
    assert proto.decode(0x100, good + b'\0').error == 'wrong_length'
    bad = proto.database.get_message_by_name('WHEEL_STATE').encode(
        {'WheelAngle': 2000.0, 'WheelRate': 0.0, 'MotorTorque': 0.0, 'Counter': 1}, strict=False)
    d = proto.decode(0x100, bad)
    assert d.error == 'out_of_range' and 'WheelAngle = 2000' in d.detail and not d.values
    pedal = proto.database.get_message_by_name('PEDALS').encode(
        {'Throttle': 150.0, 'Brake': 0.0, 'Counter': 0}, strict=False)
    assert proto.decode(0x101, pedal).error == 'out_of_range'


def test_encode_saturates_to_the_dbc_range(proto):
    d = proto.decode(0x80, proto.encode('torque', {'torque': 99.0}).data)
    assert d.values['torque'] == pytest.approx(20.0)
    d = proto.decode(0x101, proto.encode('pedals', {'throttle': -1.0, 'brake': 7.0}).data)
    assert d.values == {'throttle': 0.0, 'brake': 1.0}


@pytest.mark.parametrize(('edit', 'match'), [
    (lambda d: d['frames'].pop('torque'), "'torque' frame group is required"),
    (lambda d: d['frames'].update(horn={'message': 'PEDALS', 'roles': {}}),
     'unknown frame group.*horn; valid: wheel, pedals, status, torque'),
    (lambda d: d['frames']['wheel']['roles'].update(yaw={'signal': 'WheelRate'}),
     "unknown role 'yaw'; valid: angle, rate, motor_torque, counter"),
    (lambda d: d['frames']['wheel']['roles'].update(angle={'signal': 'Angle'}),
     "no signal 'Angle'; it has WheelAngle, WheelRate"),
    (lambda d: d['frames']['wheel'].update(message='STEER'), "no message 'STEER'; it has"),
    (lambda d: d['frames']['wheel']['roles'].pop('angle'), "needs the 'angle' role"),
    (lambda d: d['frames']['wheel']['roles']['angle'].update(scale=0.0), 'scale must be > 0'),
    (lambda d: d['frames']['wheel']['roles']['angle'].update(sign=2.0), 'sign must be 1.0'),
    (lambda d: d['frames']['wheel']['roles']['angle'].update(gain=2.0), "unknown key.*gain"),
    (lambda d: d['frames']['wheel']['roles'].update(counter={'signal': 'WheelRate'}),
     'must be an unsigned integer'),
    (lambda d: d['frames']['status']['roles'].update(status={'signal': 'Status',
                                                            'scale': 2.0}),
     'integer role'),
    (lambda d: d['frames'].update(pedals={'message': 'WHEEL_STATE',
                                          'roles': {'throttle': 'WheelAngle'}}),
     'same DBC message'),
    (lambda d: d.update(dbc='missing.dbc'), 'does not exist; fix dbc:'),
    (lambda d: d.update(bus='can0'), r'unknown key\(s\) bus'),
])
def test_bad_mappings_are_refused_naming_the_fix(tmp_path, edit, match):
    with pytest.raises(ConfigError, match=match):
        load_protocol(_mapping(tmp_path, edit))


def test_missing_mapping_file_names_the_path(tmp_path):
    with pytest.raises(ConfigError, match='nothere.yaml does not exist'):
        load_protocol(tmp_path / 'nothere.yaml')
