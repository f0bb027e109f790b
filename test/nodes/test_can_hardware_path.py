# SPDX-License-Identifier: Apache-2.0
"""The hardware path end to end: emulated wheel -CAN-> can_bridge -> vehicle_dynamics ->
torque_demand -> can_bridge -CAN-> emulated wheel, on a real python-can virtual bus.

The bridge and the emulator run in process (the virtual bus is in-process only), each on
its own executor thread; vehicle_dynamics is the real executable in its own process.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from can_helpers import (
    bridge,
    diag,
    diag_value,
    emulator,
    new_channel,
    protocol,
    publish_road,
)
from can_helpers import remove_node as _remove
from diagnostic_msgs.msg import DiagnosticArray
from ros_helpers import PARAMS

from driver_sim.can.emulator import column_step_response
from driver_sim.can.fault_injection import FaultPlan, faulty_bus_factory
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
from driver_sim.nodes import convert
from driver_sim.nodes.common import stream_qos
from driver_sim_msgs.msg import SteerCommand, VehicleState
from driver_sim_msgs.srv import SelectSteeringSource

pytestmark = pytest.mark.ros
SENSOR = stream_qos('realtime')      # best effort, deep enough for a busy test
J = DEFAULT_VEHICLE.column_inertia_kgm2
K_COL = DEFAULT_VEHICLE.column_stiffness_nm_per_rad
LAMBDA_COL = DEFAULT_VEHICLE.column_damping_nms_per_rad


def _vehicle(nodes, source: str = 'human', *, await_wheel: bool = True):
    return nodes.start('vehicle_dynamics', '--params-file', str(PARAMS / 'vehicle.yaml'),
                       '-p', f'steer_source:={source}', '-p', 'fixed_speed_mps:=20.0',
                       '-p', f'await_wheel:={str(await_wheel).lower()}')


def _running_vehicle(nodes, probe, source: str = 'human') -> list[VehicleState]:
    """A vehicle already driving, that the tests attach wheels to and detach them from."""
    states = probe.collect(VehicleState, 'vehicle_state', SENSOR)
    _vehicle(nodes, source, await_wheel=False)
    publish_road(probe)
    probe.spin_until(lambda: len(states) > 20, 30.0, 'the vehicle running')
    return states


def test_a_human_steered_trial_starts_only_once_the_wheel_is_live(nodes, probe):
    """The runner starts the CAN nodes last; the trial must not begin on a silent wheel."""
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    states = probe.collect(VehicleState, 'vehicle_state', SENSOR)
    _vehicle(nodes)
    publish_road(probe)
    probe.spin_until(lambda: diag(diags, 'vehicle_dynamics') is not None, 30.0,
                     'the vehicle up')
    probe.spin_for(2.0)
    assert states == []
    assert 'waiting for' in diag(diags, 'vehicle_dynamics')[1]
    assert 'human wheel' in diag(diags, 'vehicle_dynamics')[1]
    channel = new_channel()
    br = bridge(probe, channel)
    em = emulator(probe, channel, hand_mode='angle', hand_profile='step', hand_amplitude=0.1)
    try:
        probe.spin_until(lambda: len(states) > 100, 10.0, 'the trial to start on the wheel')
    finally:
        _remove(probe, em)
        _remove(probe, br)
    assert states[0].tick <= 5            # the first states (best effort: one may drop)
    assert sum(s.steer_input_stale for s in states[:100]) == 0


STEP_NM, STEP_AT_S, STEP_UNTIL_S = 0.5, 1.0, 4.0
STEP_ATTEMPTS = 3


def _torque_step(probe) -> tuple[dict[str, np.ndarray], list[str]]:
    """One hand-torque step on a fresh bus, bridge and device; returns the device's trace
    from the step on and what went wrong with the real-time loop meanwhile."""
    channel = new_channel()
    br = bridge(probe, channel)
    em = emulator(probe, channel, hand_mode='torque', hand_profile='step',
                  hand_amplitude=STEP_NM, hand_start_s=STEP_AT_S, column_inertia_kgm2=J)
    em.device.record()
    try:
        # The bridge and device run on their own threads; the probe is not spun meanwhile
        # so that the test process does no more than the rig's host would.
        deadline = time.monotonic() + 20.0
        while em.device.snapshot()['t_s'] < STEP_AT_S:
            assert time.monotonic() < deadline, 'the device did not start'
            time.sleep(0.01)
        before = em.device.stats()
        while em.device.snapshot()['t_s'] <= STEP_UNTIL_S:
            assert time.monotonic() < deadline, 'the device did not run 4 s in 20 s'
            time.sleep(0.01)
        after = em.device.stats()
    finally:
        _remove(probe, em)
        _remove(probe, br)
    assert after['torque_frames'] - before['torque_frames'] > 500, 'no torque from the vehicle'
    tr = em.device.trace()
    keep = (tr['t_s'] >= STEP_AT_S) & (tr['t_s'] <= STEP_UNTIL_S)
    tr = {k: v[keep] for k, v in tr.items()}
    faults = []
    # A repeated attempt's fresh column is pushed briefly by the torque for the vehicle's
    # held wheel angle; the closed form is from rest.
    if abs(tr['angle_rad'][0]) > 0.01 * STEP_NM / K_COL:
        faults.append(f"column not at rest at the step ({tr['angle_rad'][0]:.4f} rad)")
    if (lost := after['torque_timeouts'] - before['torque_timeouts']) > 0:
        faults.append(f"{lost} device torque timeouts (no torque frame for 20 ms)")
    # The bridge's own watchdog (no torque_demand from the vehicle for 20 ms) sends zero
    # torque with the enable bit clear. Either way the motor applies exactly 0 once the
    # feedback -(K d + lambda d') has come back, which that feedback never gives (before
    # it comes back, the loop's latency after the step, the demand is the exact 0 of rest).
    torque = tr['motor_torque_nm']
    back = np.flatnonzero(torque != 0.0)
    if back.size and (cut := int(np.sum(torque[back[0]:] == 0.0))) > 0:
        faults.append(f'motor cut for {cut} ticks')
    return tr, faults


def test_torque_step_moves_the_column_as_its_closed_loop_dynamics_say(nodes, probe):
    """Hand torque step T; the vehicle's force feedback -(K_col d + lambda_col d') comes back
    over CAN, so the column must follow J d'' + lambda_col d' + K_col d = T.

    That holds only while torque keeps coming: a stall of >= 20 ms (of the test process or
    the vehicle's) trips the device's torque watchdog or the bridge's torque_demand one,
    which cut the motor as a real rig's do, and the column then runs free under the hand.
    Such a stall is a fault of this shared machine, not of the loop: that attempt is
    reported and repeated, up to three times; every other attempt must meet the closed
    form. Shorter stalls (a held torque, a long device period) stay in and must be
    tolerated."""
    _running_vehicle(nodes, probe)
    for attempt in range(1, STEP_ATTEMPTS + 1):
        tr, faults = _torque_step(probe)
        if not faults:
            break
        print(f'attempt {attempt}: not real time: {"; ".join(faults)}')
    else:
        pytest.fail(f'{STEP_ATTEMPTS} torque steps, none in real time; last: {faults}')
    t, angle = tr['t_s'] - STEP_AT_S, tr['angle_rad']
    ref, _ = column_step_response(t, torque_nm=STEP_NM, inertia_kgm2=J,
                                  damping_nms_per_rad=LAMBDA_COL, stiffness_nm_per_rad=K_COL)
    x_ss = STEP_NM / K_COL
    err = angle - ref
    print(f'step response: rms err {np.sqrt(np.mean(err**2)) / x_ss:.3%}, max '
          f'{np.max(np.abs(err)) / x_ss:.3%} of x_ss={x_ss:.4f} rad; largest device period '
          f'{np.max(np.diff(tr["t_s"])) * 1e3:.1f} ms')
    assert np.sqrt(np.mean(err**2)) < 0.06 * x_ss         # 1-2 % on a quiet machine
    assert np.max(np.abs(err)) < 0.2 * x_ss
    assert np.mean(angle[t > 2.5]) == pytest.approx(x_ss, rel=0.03)     # T / K_col
    peak = t[np.argmax(angle)]
    assert peak == pytest.approx(np.pi / np.sqrt(K_COL / J - (LAMBDA_COL / (2 * J))**2),
                                 rel=0.1)


def test_wheel_angle_frames_drive_the_vehicle_state(nodes, probe):
    channel = new_channel()
    states = _running_vehicle(nodes, probe)
    br = bridge(probe, channel)
    em = emulator(probe, channel, hand_mode='angle', hand_profile='sine', hand_amplitude=0.2,
                  hand_frequency_hz=1.0)
    em.device.record()
    try:
        probe.spin_until(lambda: states and not states[-1].steer_input_stale, 10.0,
                         'the wheel steering the vehicle')
        probe.spin_for(0.2)          # past the frames sent before record() started
        n = len(states)
        probe.spin_for(1.5)
    finally:
        _remove(probe, em)
        _remove(probe, br)
    proto = protocol()
    on_wire = {proto.decode(0x100, proto.encode('wheel', {'angle': a}).data).values['angle']
               for a in em.device.trace()['angle_rad']}      # what the frames carried
    window = states[n:]
    fresh = [s for s in window if not s.steer_input_stale]
    assert len(window) > 500 and len(fresh) > 0.9 * len(window)
    assert all(s.steer_wheel_angle_rad in on_wire for s in fresh)      # exactly the wheel's
    angles = np.array([s.steer_wheel_angle_rad for s in fresh])
    assert angles.max() > 0.15 and angles.min() < -0.15
    assert any(abs(s.yaw_rate_radps) > 0.01 for s in fresh)


def test_one_steering_source_at_a_time_switched_by_the_service(nodes, probe):
    channel = new_channel()
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    states = _running_vehicle(nodes, probe, source='virtual')
    virtual = probe.node.create_publisher(SteerCommand, 'steer_cmd', SENSOR)
    probe.node.create_timer(0.02, lambda: virtual.publish(convert.steer_command(
        -0.1, 0.0, source=SteerCommand.SOURCE_VIRTUAL,
        stamp_msg=probe.node.get_clock().now().to_msg())))
    br = bridge(probe, channel)
    em = emulator(probe, channel, hand_mode='angle', hand_profile='step', hand_amplitude=0.3,
                  hand_integral_nm_per_rads=400.0)
    try:
        probe.spin_for(1.5)
        n = len(states)
        probe.spin_for(0.5)
        assert {s.steer_wheel_angle_rad for s in states[n:]} == {-0.1}   # virtual only
        probe.spin_until(lambda: diag_value(diags, 'vehicle_dynamics', 'refused_steer') > 100,
                         5.0, 'the wheel refused and counted')
        assert diag(diags, 'vehicle_dynamics')[0] == 1                  # WARN
        client = probe.node.create_client(SelectSteeringSource, 'select_steering_source')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(SelectSteeringSource.Request(
            source=SteerCommand.SOURCE_HUMAN))
        probe.spin_until(future.done, 10.0, 'the service')
        assert future.result().success
        probe.spin_for(0.2)
        refused = diag_value(diags, 'vehicle_dynamics', 'refused_steer')
        n = len(states)
        probe.spin_for(1.2)
        human = [s.steer_wheel_angle_rad for s in states[n:]]
        assert -0.1 not in human                                        # never mixed
        assert np.mean(human) == pytest.approx(0.3, abs=0.01)
        assert diag_value(diags, 'vehicle_dynamics', 'refused_steer') > refused + 20
    finally:
        _remove(probe, em)
        _remove(probe, br)


def test_silent_wheel_makes_the_vehicle_hold_and_flag_then_it_recovers(nodes, probe):
    channel = new_channel()
    states = _running_vehicle(nodes, probe)
    plan = FaultPlan()
    br = bridge(probe, channel)
    em = emulator(probe, channel, bus_factory=faulty_bus_factory(plan), hand_mode='angle',
                  hand_profile='step', hand_amplitude=0.25, reopen_backoff_s=0.02)
    try:
        probe.spin_until(lambda: states and not states[-1].steer_input_stale
                         and abs(states[-1].steer_wheel_angle_rad - 0.25) < 0.01, 10.0,
                         'the wheel steering')
        plan.unplugged = True                             # the wheel goes silent
        probe.spin_for(0.05)
        n = len(states)
        probe.spin_for(0.5)
        held = states[n:]
        assert held and all(s.steer_input_stale for s in held[10:])
        assert len({s.steer_wheel_angle_rad for s in held}) == 1        # holds the last one
        plan.unplugged = False
        probe.spin_until(lambda: not states[-1].steer_input_stale, 10.0, 'recovery')
        time.sleep(0.1)
    finally:
        _remove(probe, em)
        _remove(probe, br)
