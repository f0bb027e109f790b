# SPDX-License-Identifier: Apache-2.0
"""The trial contract: typed fields, one default each, strict JSON both ways (no ROS)."""

from __future__ import annotations

import dataclasses
import json
import re

import pytest

from driver_sim.errors import ConfigError
from driver_sim.experiment.session import Trial
from driver_sim.io.road_spec import RoadSpec
from driver_sim.trial_info import TRIAL_DEFAULTS, TrialInfo

#: The metadata a recorder wrote before TrialInfo (runner's dict merged with the event's
#: fixed fields; trimmed nested records): ``index`` duplicated ``trial_index``, no ``run_id``.
OLD_BAG_METADATA = {
    'index': 1, 'track': 2, 'speed_mps': 20.0, 'width_m': 3.5,
    'road': {'kind': 'random', 'seed': 12, 'length_m': 400.0, 'width_m': 3.5},
    'warmup_s': 2.0, 'initial_speed_mps': 20.0, 'max_duration_s': 0.0, 'duration_s': 20.0,
    'time_limit_s': 20.0, 'session': 'test_graph', 'subject': '', 'steering': 'virtual',
    'clock_mode': 'accelerated', 'description': '', 'road_seed': 12,
    'vehicle': {'mass_kg': 1673.0}, 'vehicle_file': 'params/vehicle.yaml',
    'node_parameters': {'recorder': {'storage': 'mcap'}}, 'git_revision': 'abc-dirty',
    'session_file': 'session.yaml', 'start_time_s': 22.0, 'driver_period_s': 0.05,
    'rate_hz': 500.0, 'driver': {'file': 'typical.yaml', 'truth': {'q_theta': 19.4}},
    'trial_index': 1, 'event': 'start'}


def test_to_json_and_back_gives_the_same_trial():
    info = TrialInfo(run_id='r1', session='s', trial_index=3, track=4, speed_mps=25.0,
                     width_m=2.5, warmup_s=2.0, time_limit_s=160.0, start_time_s=41.0,
                     road_seed=7, road={'kind': 'random', 'seed': 7},
                     driver={'truth': {'q_y': 0.14}}, speed_choice={'a4_mps': 32.3})
    back = TrialInfo.from_json(info.to_json())
    assert back == info
    assert json.loads(info.to_json())['run_id'] == 'r1'


def test_missing_keys_take_the_one_default():
    info = TrialInfo.from_json('{"speed_mps": 0.0}')
    assert info == dataclasses.replace(TRIAL_DEFAULTS, speed_mps=0.0)
    assert info.initial_speed_mps == 20.0 and info.warmup_s == 10.0     # section 5.1.2
    assert TrialInfo.from_json('') == TRIAL_DEFAULTS
    assert info.track is None and info.road is None and info.run_id == ''


def test_a_session_trial_takes_its_defaults_from_the_contract():
    trial = Trial(index=0, track=1, speed_mps=20.0, width_m=3.5, road=RoadSpec())
    assert trial.warmup_s == TRIAL_DEFAULTS.warmup_s
    assert trial.initial_speed_mps == TRIAL_DEFAULTS.initial_speed_mps
    assert trial.max_duration_s == TRIAL_DEFAULTS.max_duration_s


def test_an_older_bags_metadata_still_reads():
    info = TrialInfo.from_dict(OLD_BAG_METADATA)
    assert (info.trial_index, info.track, info.road_seed) == (1, 2, 12)
    assert info.time_limit_s == 20.0 and info.start_time_s == 22.0
    assert info.driver['truth']['q_theta'] == 19.4 and info.run_id == ''
    assert 'index' not in info.to_dict()        # the duplicate is not written again
    only_legacy = {k: v for k, v in OLD_BAG_METADATA.items() if k != 'trial_index'}
    assert TrialInfo.from_dict(only_legacy).trial_index == 1


def test_an_unknown_key_is_an_error_naming_it_and_the_valid_ones():
    with pytest.raises(ConfigError, match=r"bag x: unknown key 'speed' \(value 20\.0\); "
                                          r'valid keys: run_id, session'):
        TrialInfo.from_json('{"speed": 20.0}', source='bag x')


@pytest.mark.parametrize(('key', 'value'), [
    ('speed_mps', '20'), ('trial_index', 1.5), ('trial_index', True), ('track', '2'),
    ('road', [1, 2]), ('driver', None), ('session', 3), ('road_seed', 1.0),
    ('width_m', False)])
def test_a_value_of_the_wrong_type_is_an_error_naming_the_key(key, value):
    pattern = rf'trial {key} must be .*, got {re.escape(repr(value))}'
    with pytest.raises(ConfigError, match=pattern):
        TrialInfo.from_dict({key: value})


def test_bad_values_are_errors_naming_them():
    with pytest.raises(ConfigError, match=r"trial event must be one of start, end, got 'go'"):
        TrialInfo(event='go')
    with pytest.raises(ConfigError, match=r'warmup_s must be >= 0, got -1\.0'):
        TrialInfo.from_dict({'warmup_s': -1.0})
    with pytest.raises(ConfigError, match='is not JSON'):
        TrialInfo.from_json('{"speed_mps": ')
    with pytest.raises(ConfigError, match='must be a JSON object, got list'):
        TrialInfo.from_json('[1]')


def test_json_integers_of_float_fields_become_floats():
    info = TrialInfo.from_json('{"speed_mps": 20, "rate_hz": 500}')
    assert type(info.speed_mps) is float and type(info.rate_hz) is float
    assert '"speed_mps": 20.0' in info.to_json()


def test_an_events_own_fields_win_over_its_metadata():
    meta = TrialInfo(session='old', trial_index=9, speed_mps=1.0, warmup_s=5.0,
                     time_limit_s=30.0).to_json()
    info = TrialInfo.from_event(meta, session='s', trial_index=2, event='end',
                                speed_mps=20.0, warmup_s=2.0, start_time_s=12.5)
    assert (info.session, info.trial_index, info.event) == ('s', 2, 'end')
    assert (info.speed_mps, info.warmup_s, info.start_time_s) == (20.0, 2.0, 12.5)
    assert info.time_limit_s == 30.0
    with pytest.raises(ConfigError, match=r"trial event 'x' metadata_json: unknown key 'q'"):
        TrialInfo.from_event('{"q": 1}', session='s', trial_index=0, event='start',
                             speed_mps=0.0, warmup_s=0.0, start_time_s=0.0,
                             source="trial event 'x'")


def test_to_dict_copies_the_nested_records():
    info = TrialInfo(driver={'truth': {'q_y': 0.14}})
    d = info.to_dict()
    d['driver']['truth']['q_y'] = 99.0
    assert info.driver['truth']['q_y'] == 0.14


def test_a_bag_written_before_trial_info_reads_and_a_bad_one_names_bag_and_key(tmp_path):
    from driver_sim.errors import BagFormatError
    from driver_sim.io.bag import TOPIC_TYPES, TRIAL_METADATA_KEY, BagWriter, read_bag_metadata

    def bag(name: str, meta: dict) -> object:
        w = BagWriter(tmp_path / name, {'trial': TOPIC_TYPES['trial']},
                      custom_data={TRIAL_METADATA_KEY: json.dumps(meta)})
        w.close()
        return read_bag_metadata(tmp_path / name)

    info = bag('old', OLD_BAG_METADATA).trial
    assert info is not None and info.session == 'test_graph' and info.warmup_s == 2.0
    with pytest.raises(BagFormatError, match=r"bad trial metadata: unknown key 'spede'"):
        _ = bag('bad', {**OLD_BAG_METADATA, 'spede': 1.0}).trial
