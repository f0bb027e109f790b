# SPDX-License-Identifier: Apache-2.0
"""TrialRecorder: one bag per trial from raw CDR, read back by independent readers."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from driver_sim.io.bag import TOPIC_TYPES, TRIAL_METADATA_KEY, typestore
from driver_sim.io.trial_data import load_trial
from driver_sim.sim.trial_recorder import TrialRecorder, header_stamp_ns, trial_index_after_header
from driver_sim.trial_info import TrialInfo

TOPICS = {t: TOPIC_TYPES[t] for t in ('trial', 'road', 'vehicle_state', 'lateral_error')}


def _header(t_ns: int, frame_id: str = 'map') -> Any:
    T = typestore().types
    return T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=t_ns // 1_000_000_000,
                                               nanosec=t_ns % 1_000_000_000),
        frame_id=frame_id)


def _cdr(topic: str, msg: Any, *, little_endian: bool = True) -> bytes:
    return bytes(typestore().serialize_cdr(msg, TOPIC_TYPES[topic],
                                           little_endian=little_endian))


def road_cdr(trial_index: int, t_ns: int, *, frame_id: str = 'map',
             little_endian: bool = True) -> bytes:
    import numpy as np
    T = typestore().types
    return _cdr('road', T[TOPIC_TYPES['road']](
        header=_header(t_ns, frame_id), trial_index=trial_index, name=f'road {trial_index}',
        x0_m=1.0, y0_m=2.0, s_m=np.array([0.0, 500.0]), heading_rad=np.array([0.0, 0.1]),
        width_m=np.array([3.5, 3.5]), vehicle_width_m=2.0, metadata_json='{"seed": 4}'),
        little_endian=little_endian)


def state_cdr(trial_index: int, tick: int, t_ns: int, *, frame_id: str = 'map',
              little_endian: bool = True) -> bytes:
    T = typestore().types
    return _cdr('vehicle_state', T[TOPIC_TYPES['vehicle_state']](
        header=_header(t_ns, frame_id), trial_index=trial_index, tick=tick, x_m=0.2 * tick,
        y_m=0.0, yaw_rad=0.0, lateral_velocity_mps=0.0, yaw_rate_radps=0.0, speed_mps=20.0,
        longitudinal_accel_mps2=0.0, steer_wheel_angle_rad=0.001 * tick, throttle=0.0,
        steer_input_stale=False, trial_done=False), little_endian=little_endian)


def lateral_error_cdr(t_ns: int, e_m: float) -> bytes:
    T = typestore().types
    return _cdr('lateral_error', T[TOPIC_TYPES['lateral_error']](
        header=_header(t_ns), s_m=0.0, lateral_error_m=e_m, heading_error_rad=0.0,
        lane_width_m=3.5, lane_margin_m=0.75, lane_departure=abs(e_m) > 0.75,
        p95_lateral_error_m=0.0, p95_heading_error_rad=0.0, buzzer_time_s=0.0,
        warmup=False))


def trial_cdr(meta: dict[str, Any], event: str, t_ns: int) -> bytes:
    T = typestore().types
    return _cdr('trial', T[TOPIC_TYPES['trial']](
        header=_header(t_ns), session=meta['session'], trial_index=meta['trial_index'],
        event=event, speed_mps=20.0, warmup_s=1.0, metadata_json=json.dumps(meta)))


@pytest.mark.parametrize('little_endian', [True, False])
@pytest.mark.parametrize('frame_id', ['', 'a', 'map', 'abcd', 'a_longer_frame'])
def test_stamp_and_trial_index_are_read_from_raw_cdr(frame_id, little_endian):
    """Either byte order, any frame_id length (the uint32 after it is 4-aligned)."""
    t_ns = 12 * 1_000_000_000 + 345_678_901
    for raw in (road_cdr(7, t_ns, frame_id=frame_id, little_endian=little_endian),
                state_cdr(7, 3, t_ns, frame_id=frame_id, little_endian=little_endian)):
        assert header_stamp_ns(raw) == t_ns
        assert trial_index_after_header(raw) == 7
    assert header_stamp_ns(b'\x00\x01\x00\x00') is None
    assert trial_index_after_header(b'\x00\x01\x00\x00' + bytes(12)) is None


def _record_trial(rec: TrialRecorder, meta: dict[str, Any], *, n: int = 40,
                  t0_ns: int = 5_000_000_000) -> Path:
    rec.write('road', road_cdr(meta['trial_index'], t0_ns))    # latched: before the start
    path = rec.open(TrialInfo.from_dict(meta))
    rec.write('trial', trial_cdr(meta, 'start', t0_ns))
    for k in range(n):
        t = t0_ns + k * 10_000_000
        rec.write('vehicle_state', state_cdr(meta['trial_index'], k, t))
        rec.write('lateral_error', lateral_error_cdr(t, 0.02 * k))
        rec.write('vehicle_pose', b'not recorded: not one of its topics')
        if k == n // 2:
            rec.flush()
    # an unstamped message is logged at the newest time written
    rec.write('lateral_error', lateral_error_cdr(0, -1.0))
    rec.write('trial', trial_cdr(meta, 'end', t0_ns + n * 10_000_000))
    assert rec.close() == path
    return path


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_recorded_trial_reads_back_with_rosbags_and_its_own_reader(tmp_path, storage):
    rec = TrialRecorder(tmp_path, TOPICS, storage=storage)
    meta = {'session': 'pilot session/2', 'trial_index': 1, 'track': 4, 'speed_mps': 20.0,
            'warmup_s': 1.0}
    path = _record_trial(rec, meta)
    assert path == tmp_path / 'pilot_session_2' / 'trial_01_track_04'
    assert rec.bags_closed == [path] and rec.bag is None
    # metadata.yaml, read as plain YAML
    doc = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    info = TrialInfo.from_dict(meta)
    assert json.loads(doc['custom_data'][TRIAL_METADATA_KEY]) == info.to_dict()
    assert doc['storage_identifier'] == storage
    # rosbags' high-level reader, with the type definitions the bag carries
    rows: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path]) as reader:
        for conn, t_ns, raw in reader.messages():
            rows.setdefault(conn.topic, []).append((t_ns, reader.deserialize(raw,
                                                                            conn.msgtype)))
    assert {t: len(r) for t, r in rows.items()} == {'/road': 1, '/trial': 2,
                                                    '/vehicle_state': 40, '/lateral_error': 41}
    rows = {t.lstrip('/'): r for t, r in rows.items()}      # absolute names in the bag
    road_t, road = rows['road'][0]
    assert (road_t, road.trial_index, road.name) == (5_000_000_000, 1, 'road 1')
    assert road.s_m.tolist() == [0.0, 500.0]
    assert [m.event for _, m in rows['trial']] == ['start', 'end']
    states = rows['vehicle_state']
    assert [m.tick for _, m in states] == list(range(40))
    # log time = header stamp
    assert all(t == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for t, m in states)
    assert [m.lateral_error_m for _, m in rows['lateral_error']][:3] == [0.0, 0.02, 0.04]
    assert rows['lateral_error'][-1][0] == states[-1][0]           # the unstamped one
    # and driver_sim's own reader agrees
    data = load_trial(path)
    assert data.metadata == info and data.road is not None and data.road.name == 'road 1'
    assert data.stream('vehicle_state')['tick'].tolist() == list(range(40))


def test_a_recorded_mcap_decodes_with_mcap_ros2_and_no_type_registration(tmp_path):
    path = _record_trial(TrialRecorder(tmp_path, TOPICS), {'session': 's', 'trial_index': 0})
    counts: dict[str, int] = {}
    with next(path.glob('*.mcap')).open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == '/vehicle_state':
                assert message.log_time == (msg.header.stamp.sec * 10**9
                                            + msg.header.stamp.nanosec)
                assert msg.x_m == pytest.approx(0.2 * msg.tick)
    assert counts == {'/road': 1, '/trial': 2, '/vehicle_state': 40, '/lateral_error': 41}


def test_each_trial_gets_its_own_bag_and_only_its_own_road(tmp_path):
    rec = TrialRecorder(tmp_path, TOPICS)
    rec.write('vehicle_state', state_cdr(0, 0, 1))     # no bag open: dropped, no error
    rec.write('road', road_cdr(0, 1_000))
    first = rec.open(TrialInfo(session='x', trial_index=0))
    second = rec.open(TrialInfo(session='x', trial_index=1))     # closes the first
    again = rec.open(TrialInfo(session='x', trial_index=1))      # never overwrites
    rec.close()
    assert rec.close() is None                                 # nothing open
    assert (first.name, second.name, again.name) == ('trial_00', 'trial_01', 'trial_01_2')
    assert rec.bags_closed == [first, second, again]
    assert load_trial(first).road is not None                  # its road, replayed on open
    assert load_trial(second).road is None                     # trial 0's road is not its
    bare = TrialRecorder(tmp_path / 'u', TOPICS)
    assert bare.open(TrialInfo()) == tmp_path / 'u' / 'standalone' / 'trial_00'
    bare.close()
