# SPDX-License-Identifier: Apache-2.0
"""Bags without ROS: write, flush, kill, salvage, read back; corrupt and incomplete bags."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from driver_sim.errors import BagFormatError, ConfigError
from driver_sim.io.bag import BagWriter, read_bag_metadata, typestore
from driver_sim.io.bag_salvage import salvage_bag
from driver_sim.io.trial_data import load_trial

STATE = 'driver_sim_msgs/msg/VehicleState'

WRITER = textwrap.dedent("""
    import sys, time
    from driver_sim.io.bag import BagWriter, typestore
    sys.path.insert(0, {testdir!r})
    from test_bag import state_cdr
    w = BagWriter({path!r}, {{'vehicle_state': {STATE!r}}}, storage={storage!r})
    t0 = time.monotonic()
    k = 0
    while True:                       # 1 kHz until killed
        w.write('vehicle_state', k * 1_000_000, state_cdr(k))
        k += 1
        if k % 200 == 0:              # flush every 0.2 s of data
            w.flush()
            print(k, flush=True)
        while time.monotonic() < t0 + k * 1e-3:
            pass
""")


def state_cdr(k: int) -> bytes:
    """A VehicleState at tick k, stamped k ms, serialized by rosbags (no ROS)."""
    store = typestore()
    T = store.types
    header = T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=k // 1000, nanosec=(k % 1000) * 1_000_000),
        frame_id='map')
    msg = T[STATE](header=header, trial_index=0, tick=k, x_m=float(k), y_m=0.0, yaw_rad=0.0,
                   lateral_velocity_mps=0.0, yaw_rate_radps=0.0, speed_mps=20.0,
                   longitudinal_accel_mps2=0.0, steer_wheel_angle_rad=0.001 * k, throttle=0.0,
                   steer_input_stale=False, trial_done=False)
    return bytes(store.serialize_cdr(msg, STATE))


def test_writer_round_trip_and_independent_decode(tmp_path):
    w = BagWriter(tmp_path / 'b', {'vehicle_state': STATE}, custom_data={'k': 'v'})
    for k in range(300):
        w.write('vehicle_state', k * 1_000_000, state_cdr(k))
    w.close()
    data = load_trial(tmp_path / 'b')
    np.testing.assert_array_equal(data.stream('vehicle_state')['tick'], np.arange(300))
    assert read_bag_metadata(tmp_path / 'b').custom_data == {'k': 'v'}
    with next((tmp_path / 'b').glob('*.mcap')).open('rb') as f:
        msgs = [m for *_, m in make_reader(f, decoder_factories=[DecoderFactory()])
                .iter_decoded_messages()]
    assert [m.tick for m in msgs] == list(range(300))


def test_writer_refuses_to_overwrite(tmp_path):
    (tmp_path / 'b').mkdir()
    with pytest.raises(ConfigError, match='exists already, not overwriting'):
        BagWriter(tmp_path / 'b', {'vehicle_state': STATE})


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_killed_writer_keeps_everything_up_to_its_last_flush(tmp_path, storage):
    path = tmp_path / 'killed'
    code = WRITER.format(path=str(path), storage=storage, STATE=STATE,
                         testdir=os.path.dirname(__file__))
    p = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    flushed = 0
    deadline = time.monotonic() + 60
    while flushed < 1000 and time.monotonic() < deadline:
        flushed = int(p.stdout.readline() or 0)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    with pytest.raises(BagFormatError, match='has no metadata.yaml'):
        load_trial(path)
    report = salvage_bag(path)
    ticks = load_trial(report.output).stream('vehicle_state')['tick']
    assert ticks.size >= flushed            # everything flushed, and maybe more
    assert ticks.tolist() == list(range(ticks.size))
    assert not path.exists()      # a killed writer never takes the bag's name
    left = tmp_path / 'killed.partial' / 'killed'
    assert (left / f'killed.{"mcap" if storage == "mcap" else "db3"}').exists()  # untouched


def test_truncated_mcap_is_reported_and_salvageable(tmp_path):
    w = BagWriter(tmp_path / 'b', {'vehicle_state': STATE})
    for k in range(3000):
        w.write('vehicle_state', k * 1_000_000, state_cdr(k))
        if k % 500 == 499:
            w.flush()
    w.close()
    mcap_file = next((tmp_path / 'b').glob('*.mcap'))
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[: len(data) * 2 // 3])          # cut the file
    with pytest.raises(BagFormatError, match='cannot be read|bag salvage'):
        load_trial(tmp_path / 'b')
    report = salvage_bag(tmp_path / 'b')
    assert report.truncated and 0 < report.messages < 3000
    ticks = load_trial(report.output).stream('vehicle_state')['tick']
    assert ticks.tolist() == list(range(ticks.size))


def test_garbage_file_is_a_bag_format_error(tmp_path):
    w = BagWriter(tmp_path / 'b', {'vehicle_state': STATE})
    w.write('vehicle_state', 0, state_cdr(0))
    w.close()
    next((tmp_path / 'b').glob('*.mcap')).write_bytes(b'not an mcap file at all' * 10)
    with pytest.raises(BagFormatError):
        load_trial(tmp_path / 'b')


def test_missing_topic_is_named_with_what_is_there(tmp_path):
    w = BagWriter(tmp_path / 'b', {'vehicle_state': STATE,
                                   'steer_cmd': 'driver_sim_msgs/msg/SteerCommand'})
    w.write('vehicle_state', 0, state_cdr(0))
    w.close()
    with pytest.raises(BagFormatError, match=r'no lateral_error messages \(topics with data: '
                                             r'vehicle_state\)'):
        load_trial(tmp_path / 'b').stream('lateral_error')


def _stored(path) -> dict:
    """metadata.yaml's topics, read with PyYAML alone: name -> (count, offered QoS)."""
    import yaml
    doc = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return {t['topic_metadata']['name']: (t['message_count'],
                                          t['topic_metadata']['offered_qos_profiles'])
            for t in doc['topics_with_message_count']}


@pytest.mark.parametrize(('mode', 'stream_qos'), [('realtime', ('best_effort', 200)),
                                                  ('accelerated', ('reliable', 2000))])
def test_bags_store_absolute_names_and_the_offered_qos_ros2_bag_play_uses(tmp_path, mode,
                                                                         stream_qos):
    """`ros2 bag play` re-publishes a topic with the QoS its recorded publishers offered:
    road and trial transient local (latched again), streams as the run's clock mode had
    them (topic table, driver_sim.topics.qos_spec)."""
    store = typestore()
    w = BagWriter(tmp_path / 'b', {'road': 'driver_sim_msgs/msg/Road',
                                   'vehicle_state': STATE,
                                   '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'},
                  clock_mode=mode)
    for k in range(10):
        w.write('vehicle_state', k * 1_000_000, state_cdr(k))
    w.close()
    stored = _stored(tmp_path / 'b')
    assert set(stored) == {'/road', '/vehicle_state', '/diagnostics'}
    (road_qos,) = stored['/road'][1]
    assert (road_qos['reliability'], road_qos['durability'], road_qos['depth']) == \
        ('reliable', 'transient_local', 1)
    (state_qos,) = stored['/vehicle_state'][1]
    assert (state_qos['reliability'], state_qos['depth']) == stream_qos
    assert state_qos['durability'] == 'volatile' and stored['/vehicle_state'][0] == 10
    assert store is typestore()
    data = load_trial(tmp_path / 'b')                 # the table's names to the reader
    assert data.stream('vehicle_state')['tick'].tolist() == list(range(10))


def test_mcap_chunks_are_zstd_unless_asked_not_and_both_decode_independently(tmp_path):
    sizes = {}
    for kind in ('zstd', 'none'):
        w = BagWriter(tmp_path / kind, {'vehicle_state': STATE}, compression=kind)
        for k in range(3000):
            w.write('vehicle_state', k * 1_000_000, state_cdr(k))
        w.close()
        mcap_file = next((tmp_path / kind).glob('*.mcap'))
        sizes[kind] = mcap_file.stat().st_size
        with mcap_file.open('rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            chunks = reader.get_summary().chunk_indexes
            assert chunks and {c.compression for c in chunks} == \
                {'zstd' if kind == 'zstd' else ''}
            ticks = [m.tick for *_, m in reader.iter_decoded_messages()]
        assert ticks == list(range(3000))
    assert sizes['zstd'] < 0.5 * sizes['none']
    with pytest.raises(ConfigError, match="unknown compression 'lz4'; valid: zstd, none"):
        BagWriter(tmp_path / 'x', {'vehicle_state': STATE}, compression='lz4')


def test_an_older_bag_with_relative_names_and_no_qos_still_reads(tmp_path):
    """Bags written before topic names were absolute: ``vehicle_state``, no offered QoS,
    no compression (rosbags' own writer, as BagWriter wrote them then)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    store = typestore()
    w = Writer(tmp_path / 'old', version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conn = w.add_connection('vehicle_state', STATE, typestore=store)
    for k in range(50):
        w.write(conn, k * 1_000_000, state_cdr(k))
    w.close()
    assert _stored(tmp_path / 'old') == {'vehicle_state': (50, [])}
    data = load_trial(tmp_path / 'old')
    assert data.stream('vehicle_state')['tick'].tolist() == list(range(50))
    meta = read_bag_metadata(tmp_path / 'old')
    assert meta.counts == {'vehicle_state': 50} and meta.qos == {'vehicle_state': []}
    assert meta.stored == {'vehicle_state': 'vehicle_state'}
    assert meta.duration_s == pytest.approx(0.049)


def test_salvage_keeps_the_names_and_the_offered_qos(tmp_path):
    w = BagWriter(tmp_path / 'b', {'road': 'driver_sim_msgs/msg/Road', 'vehicle_state': STATE},
                  clock_mode='accelerated')
    for k in range(100):
        w.write('vehicle_state', k * 1_000_000, state_cdr(k))
    w.flush()                                   # killed here: no summary, no metadata.yaml
    partial = w.partial_path
    report = salvage_bag(partial, tmp_path / 'out')
    assert report.per_topic == {'vehicle_state': 100}
    stored = _stored(tmp_path / 'out')
    assert stored['/road'][1][0]['durability'] == 'transient_local'
    assert stored['/vehicle_state'][1][0]['depth'] == 2000
