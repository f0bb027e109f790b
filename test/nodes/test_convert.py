# SPDX-License-Identifier: Apache-2.0
"""nodes.convert: every builder, through CDR, back to core values (and read offline alike).

Each message goes through rclpy's serialization (what the graph sends) and is read back by
the ``*_from_msg`` inverse where there is one, and by rosbags with the packaged ``.msg`` text
(what the offline reader of ``io.trial_data`` does), so the two definitions cannot drift.
Skipped without rclpy and the built driver_sim_msgs (test/nodes/conftest.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose
from rclpy.serialization import deserialize_message, serialize_message

from driver_sim.core.driver_step import DriverSample
from driver_sim.core.lateral_error import LateralErrorSample
from driver_sim.core.road import Road
from driver_sim.io.bag import typestore
from driver_sim.nodes import convert
from driver_sim_msgs.msg import SteerCommand, StepAck

ROAD = Road([0.0, 100.0, 250.0], [0.0, 0.3, -0.2], [3.5, 3.0, 3.2], x0_m=10.0, y0_m=-5.0,
            name='test_road', metadata={'seed': 7, 'kind': 'random'})


def _wire(msg: Any) -> Any:
    """msg -> CDR -> msg, as a subscriber in another process gets it."""
    return deserialize_message(serialize_message(msg), type(msg))


def _offline(msg: Any) -> Any:
    """msg -> CDR -> rosbags object, as io.trial_data reads a bag."""
    module, name = type(msg).__module__.split('.')[0], type(msg).__name__
    return typestore().deserialize_cdr(serialize_message(msg), f'{module}/msg/{name}')


@pytest.mark.parametrize('t_s', [0.0, 1.5, 123.456789012, 86400.000000001, 1e-9])
def test_stamp_and_seconds_are_inverse_to_the_nanosecond(t_s):
    st = _wire(convert.stamp(t_s))
    assert 0 <= st.nanosec < 1_000_000_000
    assert st.sec * 1_000_000_000 + st.nanosec == int(round(t_s * 1e9))
    assert abs(convert.seconds(st) - t_s) <= 0.5e-9 + 1e-15 * t_s


def test_road_msg_and_road_from_msg_round_trip():
    msg = _wire(convert.road_msg(ROAD, trial_index=3, vehicle_width_m=1.9, t_s=2.5))
    back = convert.road_from_msg(msg)
    for name in ('s_m', 'heading_rad', 'width_m'):
        assert_allclose(getattr(back, name), getattr(ROAD, name), rtol=0, atol=0)
    assert (back.x0_m, back.y0_m, back.name, back.metadata) == (10.0, -5.0, 'test_road',
                                                                 ROAD.metadata)
    assert (msg.trial_index, msg.vehicle_width_m, msg.header.frame_id) == (3, 1.9, 'map')
    assert convert.seconds(msg.header.stamp) == 2.5
    off = _offline(msg)
    assert off.s_m.tolist() == ROAD.s_m.tolist() and off.name == 'test_road'


def test_vehicle_state_and_vehicle_state_array_round_trip():
    state = np.array([12.0, -3.5, 0.25, 0.4, -0.05, 21.0, 0.7, -0.8])   # + filter states
    msg = _wire(convert.vehicle_state(state, t_s=4.002, trial_index=2, tick=2001,
                                      steer_rad=-0.12, throttle=0.3, accel_mps2=0.5,
                                      stale=True, done=False))
    assert_allclose(convert.vehicle_state_array(msg), state[:6], rtol=0, atol=0)
    assert (msg.trial_index, msg.tick, msg.steer_wheel_angle_rad, msg.throttle,
            msg.longitudinal_accel_mps2, msg.steer_input_stale, msg.trial_done) == \
        (2, 2001, -0.12, 0.3, 0.5, True, False)
    assert convert.seconds(msg.header.stamp) == pytest.approx(4.002, abs=1e-9)
    off = _offline(msg)
    assert (off.tick, off.x_m, off.speed_mps) == (2001, 12.0, 21.0)


# trial_event / trial_from_msg round trips: test_convert_trial_event.py (TrialInfo)


def test_lateral_error_carries_the_sample_and_the_live_figures():
    sample = LateralErrorSample(s_m=123.4, lateral_error_m=-0.81, heading_error_rad=0.02)
    src = convert.vehicle_state(np.zeros(6), t_s=3.3, trial_index=0, tick=0, steer_rad=0.0,
                                throttle=0.0, accel_mps2=0.0, stale=False, done=False)
    msg = _wire(convert.lateral_error(sample, stamp_msg=src.header.stamp, width_m=3.5,
                                      margin_m=0.75, departure=True, p95_e_m=0.6,
                                      p95_heading_rad=0.03, buzzer_time_s=1.25, warmup=False))
    assert (msg.s_m, msg.lateral_error_m, msg.heading_error_rad) == (123.4, -0.81, 0.02)
    assert (msg.lane_width_m, msg.lane_margin_m, msg.lane_departure) == (3.5, 0.75, True)
    assert (msg.p95_lateral_error_m, msg.p95_heading_error_rad, msg.buzzer_time_s,
            msg.warmup) == (0.6, 0.03, 1.25, False)
    assert msg.header.stamp == src.header.stamp
    off = _offline(msg)
    assert (off.lateral_error_m, off.buzzer_time_s, off.lane_departure) == (-0.81, 1.25, True)


def test_driver_internals_carries_the_driver_sample():
    offsets = np.linspace(-0.5, 0.5, 81)
    sample = DriverSample(time_s=1.0, steer_wheel_angle_rad=0.1, steer_wheel_rate_radps=2.0,
                          held_input_rad=0.09, steer_offset_rad=0.0, lqr_output_rad=0.2,
                          nms_input_rad=0.15, noise_rad=-0.01, saturated=True,
                          preview_offsets_m=offsets, s_p0_m=55.0, design_speed_mps=20.0,
                          preview_spacing_m=1.0, pedals=None, target_speed_mps=None)
    msg = _wire(convert.driver_internals(sample, stamp_msg=convert.stamp(1.0), model='G_VII'))
    assert (msg.model, msg.design_speed_mps, msg.preview_spacing_m, msg.s_p0_m) == \
        ('G_VII', 20.0, 1.0, 55.0)
    assert (msg.steer_wheel_angle_rad, msg.lqr_output_rad, msg.nms_input_rad, msg.noise_rad,
            msg.saturated) == (0.1, 0.2, 0.15, -0.01, True)
    assert np.asarray(msg.preview_offsets_m).tolist() == offsets.tolist()
    assert np.asarray(_offline(msg).preview_offsets_m).tolist() == offsets.tolist()


def test_steer_command_pedals_torque_and_ack_carry_their_values():
    st = convert.stamp(9.5)
    cmd = _wire(convert.steer_command(0.3, -1.2, source=SteerCommand.SOURCE_VIRTUAL,
                                      stamp_msg=st, stale=True))
    assert (cmd.source, cmd.steer_wheel_angle_rad, cmd.steer_wheel_rate_radps, cmd.stale) == \
        (1, 0.3, -1.2, True)
    assert cmd.header.stamp == st
    assert _offline(cmd).steer_wheel_rate_radps == -1.2
    ped = _wire(convert.pedals(0.4, 0.0, stamp_msg=st))
    assert (ped.throttle_ratio, ped.brake_ratio, ped.stale, ped.header.stamp) == \
        (0.4, 0.0, False, st)
    tq = _wire(convert.torque_demand(-2.5, t_s=9.5))
    assert (tq.column_torque_nm, tq.header.stamp) == (-2.5, st)
    ack = _wire(convert.ack(node_name='recorder', trial_index=3, tick=12500,
                            status=StepAck.STATUS_STEP, t_s=9.5))
    assert (ack.node_name, ack.trial_index, ack.tick, ack.status) == \
        ('recorder', 3, 12500, 'step')
    assert _offline(ack).tick == 12500


@pytest.mark.parametrize('yaw', [0.0, 0.7, -2.9, np.pi - 1e-6])
def test_pose_carries_position_and_yaw(yaw):
    p = _wire(convert.pose(np.array([3.0, -4.0, yaw, 0.0, 0.0, 20.0]), t_s=1.0))
    assert (p.pose.position.x, p.pose.position.y, p.header.frame_id) == (3.0, -4.0, 'map')
    q = p.pose.orientation
    assert_allclose(2.0 * np.arctan2(q.z, q.w), yaw, atol=1e-12)
    assert_allclose(q.z ** 2 + q.w ** 2, 1.0, rtol=1e-12)


def test_road_markers_and_path_lie_on_the_spine_and_the_lane_edges():
    markers = _wire(convert.road_markers(ROAD, t_s=0.0, spacing_m=5.0))
    spine, left, right = markers.markers
    assert [m.ns for m in markers.markers] == ['spine', 'left_edge', 'right_edge']
    s = np.arange(0.0, 255.0, 5.0)
    x, y = ROAD.position_at(s)
    xy = lambda m: np.array([[p.x, p.y] for p in m.points])     # noqa: E731
    assert_allclose(xy(spine), np.c_[x, y], atol=1e-12)
    # the edges are W/2 from the spine, left edge to the left of the heading
    psi, half = ROAD.heading_at(s), ROAD.width_at(s) / 2.0
    assert_allclose(np.hypot(*(xy(left) - xy(spine)).T), half, atol=1e-9)
    assert_allclose(np.hypot(*(xy(right) - xy(spine)).T), half, atol=1e-9)
    d = xy(left) - xy(spine)
    assert np.all(np.cos(psi) * d[:, 1] - np.sin(psi) * d[:, 0] > 0)
    path = _wire(convert.road_path(ROAD, t_s=0.0, spacing_m=5.0))
    pts = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
    assert_allclose(pts, np.c_[x, y], atol=1e-12)
    yaw = [2.0 * np.arctan2(p.pose.orientation.z, p.pose.orientation.w) for p in path.poses]
    assert_allclose(yaw, psi, atol=1e-12)
