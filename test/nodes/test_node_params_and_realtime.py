# SPDX-License-Identifier: Apache-2.0
"""Nodes as processes: bad parameter files, the latched road, real-time staleness."""

from __future__ import annotations

import json

import pytest
from rclpy.qos import qos_profile_sensor_data
from ros_helpers import PARAMS

from driver_sim.nodes.common import LATCHED_QOS
from driver_sim_msgs.msg import Road, VehicleState

pytestmark = pytest.mark.ros


def _wait_exit(proc, timeout_s: float = 30.0) -> int:
    return proc.wait(timeout=timeout_s)


def test_integer_for_a_float_parameter_exits_2_naming_the_key(nodes, tmp_path):
    bad = tmp_path / 'vehicle.yaml'
    bad.write_text((PARAMS / 'vehicle.yaml').read_text().replace('mass_kg: 1673.0',
                                                                 'mass_kg: 1673'))
    p = nodes.start('vehicle_dynamics', '--params-file', str(bad))
    assert _wait_exit(p) == 2
    log = nodes.log('vehicle_dynamics')
    assert "parameter 'mass_kg'" in log and 'fatal' in log


def test_out_of_range_parameter_exits_2_naming_the_key(nodes):
    p = nodes.start('vehicle_dynamics', '-p', 'rate_hz:=-5.0')
    assert _wait_exit(p) == 2
    assert "parameter 'rate_hz'" in nodes.log('vehicle_dynamics')


def test_unknown_clock_mode_is_refused(nodes):
    p = nodes.start('lateral_error_monitor', '-p', 'clock_mode:=fast')
    assert _wait_exit(p) != 0


def test_road_server_latches_the_road_for_late_subscribers(nodes, probe):
    nodes.start('road_server', '-p', 'kind:=curve_180', '-p', 'radius_m:=94.0',
                '-p', 'width_m:=2.8')
    probe.spin_for(2.0)             # subscribe only after it has published
    roads = probe.collect(Road, 'road', LATCHED_QOS)
    probe.spin_until(lambda: roads, 20.0, 'the latched road')
    road = roads[0]
    assert road.name == 'curve_180' and set(road.width_m) == {2.8}
    assert json.loads(road.metadata_json)['radius_m'] == 94.0
    assert abs(road.heading_rad[-1] - road.heading_rad[0] - 3.141592653589793) < 1e-9


def test_realtime_vehicle_runs_at_500_hz_and_flags_missing_steering(nodes, probe):
    """Nobody steers: the vehicle keeps going at 500 Hz and flags its input as stale."""
    states = probe.collect(VehicleState, 'vehicle_state', qos_profile_sensor_data)
    nodes.start('road_server', '-p', 'kind:=straight', '-p', 'length_m:=3000.0')
    nodes.start('vehicle_dynamics', '--params-file', str(PARAMS / 'vehicle.yaml'),
                '-p', 'fixed_speed_mps:=25.0')
    probe.spin_until(lambda: len(states) > 50, 30.0, 'vehicle states')
    n0, t0 = len(states), states[-1].header.stamp
    probe.spin_for(2.0)
    n1, t1 = len(states), states[-1].header.stamp
    dt = (t1.sec - t0.sec) + (t1.nanosec - t0.nanosec) * 1e-9
    ticks = states[-1].tick - states[n0 - 1].tick
    assert abs(ticks / dt - 500.0) < 25.0          # the stamps advance 2 ms per tick
    assert n1 - n0 > 0.8 * ticks                   # and (nearly) every tick arrives
    assert all(s.steer_input_stale for s in states[n0:])
    assert abs(states[-1].speed_mps - 25.0) < 1e-12
