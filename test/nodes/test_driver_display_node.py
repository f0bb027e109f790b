# SPDX-License-Identifier: Apache-2.0
"""driver_display as a process: real road and vehicle_state publishers, frame timing back."""

from __future__ import annotations

import math
import os
import subprocess

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray

from driver_sim.core.road_generators import straight_road
from driver_sim.experiment.processes import executable
from driver_sim.io.trial_data import load_trial
from driver_sim.nodes import convert
from driver_sim.nodes.common import LATCHED_QOS, stream_qos
from driver_sim.trial_info import TrialInfo
from driver_sim_msgs.msg import FrameTiming, Road, TrialEvent, VehicleState

pytestmark = pytest.mark.ros
pytest.importorskip('panda3d')


def test_the_display_renders_offscreen_and_stamps_each_frame_with_the_state_it_shows(
        nodes, probe, tmp_path):
    timing = probe.collect(FrameTiming, 'frame_timing', stream_qos('realtime'))
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    nodes.start('recorder', '-p', f'out_dir:={tmp_path / "bags"}')
    nodes.start('driver_display', '-p', 'display:=offscreen', '-p', 'width_px:=320',
                '-p', 'height_px:=180', '-p', 'frame_rate_hz:=60.0')
    road = straight_road(3000.0, 3.5)
    probe.node.create_publisher(Road, 'road', LATCHED_QOS).publish(
        convert.road_msg(road, trial_index=0, vehicle_width_m=2.0, t_s=0.0))
    now = lambda: probe.node.get_clock().now().nanoseconds * 1e-9  # noqa: E731
    probe.node.create_publisher(TrialEvent, 'trial', LATCHED_QOS).publish(
        convert.trial_event(TrialInfo(trial_index=0, trial_count=1, road_seed=3,
                                      start_time_s=now()), event='start'))
    states = probe.node.create_publisher(VehicleState, 'vehicle_state',
                                         stream_qos('realtime'))
    sent: dict[int, float] = {}

    def publish() -> None:                               # 200 Hz, wall-clock stamps
        k = len(sent)
        t = now()
        msg = convert.vehicle_state([20.0 + 0.1 * k, 0.0, 0.0, 0.0, 0.0, 25.0], t_s=t,
                                    trial_index=0, tick=k, steer_rad=0.0, throttle=0.0,
                                    accel_mps2=0.0, stale=False, done=False)
        sent[k] = convert.seconds(msg.header.stamp)
        states.publish(msg)

    probe.node.create_timer(0.005, publish)
    shown = lambda: [m for m in timing if math.isfinite(m.state_age_s)]  # noqa: E731
    probe.spin_until(lambda: len(shown()) >= 40, 90.0, '40 frames showing a state')
    probe.spin_until(lambda: any(s.name == 'driver_display' for a in diags for s in a.status),
                     30.0, 'the display on /diagnostics')
    frames = shown()
    for m in frames:
        assert m.state_stamp_s == pytest.approx(sent[m.state_tick], abs=1e-6)
        age = convert.seconds(m.header.stamp) - m.state_stamp_s
        assert m.state_age_s == pytest.approx(age, abs=1e-6) and m.state_age_s > 0.0
    counters = [m.frame for m in timing]
    assert counters == sorted(counters) and len(set(counters)) == len(counters)
    assert len({m.state_tick for m in frames}) > len(frames) // 2   # newer states shown
    assert all(m.frame_interval_s > 0.0 for m in frames if m.frame > 0)   # 0: the first
    status = [s for a in diags for s in a.status if s.name == 'driver_display'][-1]
    keys = {kv.key for kv in status.values}
    assert {'rate_hz', 'state_age_p95_ms', 'frame_interval_p95_ms'} <= keys
    # a standalone recorder has no run to wait for its streams to match (a run's does,
    # `nodes.matching`): under load it met the display only after the 40 frames, so wait
    # until its /diagnostics count some of the display's frames
    def recorded_frames() -> int:
        got = [kv.value for a in diags for s in a.status if s.name == 'recorder'
               for kv in s.values if kv.key == 'messages_frame_timing']
        return int(got[-1]) if got else 0

    probe.spin_until(lambda: recorded_frames() >= 5, 60.0, 'the recorder recording frames')
    assert nodes.stop('driver_display') == 0
    assert nodes.stop('recorder') == 0                   # the frame timing is in the bag
    # (a standalone recorder opens a bag on the first data and another on the start event;
    # best effort: it may miss frames while it switches, so no count is asserted)
    bags = sorted((tmp_path / 'bags' / 'standalone').glob('trial_00*'))
    rows = [r for r in (load_trial(b).streams.get('frame_timing') for b in bags) if r]
    shown_rows = [(int(k), st) for r in rows for k, st, a in
                  zip(r['state_tick'], r['state_stamp_s'], r['state_age_s']) if np.isfinite(a)]
    assert len(shown_rows) >= 5
    for tick, stamp in shown_rows:
        assert stamp == pytest.approx(sent[tick], abs=1e-6)


def test_window_without_a_display_is_one_line_naming_the_parameter_and_exit_2(tmp_path,
                                                                               domain_id):
    env = {k: v for k, v in os.environ.items() if k not in ('DISPLAY', 'WAYLAND_DISPLAY')}
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=str(tmp_path))
    out = subprocess.run([executable('driver_display'), '--ros-args', '-p', 'display:=window'],
                         env=env, capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 2, out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stderr
    assert 'parameter display is window' in lines[0]
    assert 'display:=offscreen' in lines[0] and 'display:=none' in lines[0]
