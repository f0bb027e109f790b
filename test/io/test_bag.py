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
