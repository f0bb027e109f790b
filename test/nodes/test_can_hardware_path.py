# SPDX-License-Identifier: Apache-2.0
"""The hardware path end to end: emulated wheel -CAN-> can_bridge -> vehicle_dynamics ->
torque_demand -> can_bridge -CAN-> emulated wheel, on a real python-can virtual bus.

The bridge and the emulator run in process (the virtual bus is in-process only), each on
its own executor thread; vehicle_dynamics is the real executable in its own process.

The tests assert what the path guarantees whatever this host's load: the trial waits for a
live wheel, the force feedback is -(K_col d + lambda_col d') of the wheel's own state, and a
loop delayed beyond its stability margin is cut by the bridge's column guard (the delay is
injected). How fast the loop runs on a given machine is measured by bench/can_latency.py.
"""

from __future__ import annotations

import collections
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

from driver_sim.can.emulator import fit_loop_delay_s
from driver_sim.can.fault_injection import FaultPlan, faulty_bus_factory
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
from driver_sim.nodes import convert
from driver_sim.nodes.common import stream_qos
from driver_sim_msgs.msg import SteerCommand, TorqueDemand, VehicleState
from driver_sim_msgs.srv import SelectSteeringSource

pytestmark = pytest.mark.ros
SENSOR = stream_qos('realtime')      # best effort, deep enough for a busy test
J = DEFAULT_VEHICLE.column_inertia_kgm2
K_COL = DEFAULT_VEHICLE.column_stiffness_nm_per_rad
LAMBDA_COL = DEFAULT_VEHICLE.column_damping_nms_per_rad


def _vehicle(nodes, source: str = 'human', *ros_args: str, await_wheel: bool = True):
    # normal scheduling, as the bridge and the emulator in this (unprivileged) test process:
    # a SCHED_FIFO vehicle starved them beside a CPU hog (130 of 1500 states reached the
    # probe, 3-7 torque-watchdog cuts). The real-time figures are bench/can_latency.py's.
    return nodes.start('vehicle_dynamics', '--params-file', str(PARAMS / 'vehicle.yaml'),
                       '-p', f'steer_source:={source}', '-p', 'fixed_speed_mps:=20.0',
                       '-p', f'await_wheel:={str(await_wheel).lower()}',
                       '-p', 'realtime.sched_priority:=0', *ros_args)


def _running_vehicle(nodes, probe, source: str = 'human', *ros_args: str,
                     ) -> list[VehicleState]:
    """A vehicle already driving, that the tests attach wheels to and detach them from."""
    states = probe.collect(VehicleState, 'vehicle_state', SENSOR)
    _vehicle(nodes, source, *ros_args, await_wheel=False)
    publish_road(probe)
    probe.spin_until(lambda: len(states) > 20, 30.0, 'the vehicle running')
    return states


def _waiting_reports(diags: list[DiagnosticArray]) -> int:
    """vehicle_dynamics reports (1 Hz) saying it waits for the human wheel."""
    return sum(1 for a in diags for st in a.status
               if st.name == 'vehicle_dynamics' and 'human wheel' in st.message)


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_a_human_steered_trial_starts_only_once_the_wheel_is_live(nodes, probe):
    """The runner starts the CAN nodes last; the trial must not begin on a silent wheel."""
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    states = probe.collect(VehicleState, 'vehicle_state', SENSOR)
    steer = probe.collect(SteerCommand, 'steer_cmd', SENSOR)
    _vehicle(nodes)
    publish_road(probe)
    # two reports a second apart, both with the road and the start, both still waiting
    probe.spin_until(lambda: _waiting_reports(diags) >= 2, 30.0,
                     'the vehicle waiting for the human wheel')
    assert states == []
    assert 'waiting for' in diag(diags, 'vehicle_dynamics')[1]
    channel = new_channel()
    br = bridge(probe, channel)
    em = emulator(probe, channel, hand_mode='angle', hand_profile='step', hand_amplitude=0.1)
    try:
        probe.spin_until(lambda: len(states) > 20 and steer, 60.0,
                         'the trial to start on the wheel')
    finally:
        _remove(probe, em)
        _remove(probe, br)
    first = min(states, key=lambda s: s.tick)
    assert first.tick <= 5                     # the first states (best effort: one may drop)
    # the trial began after the wheel's first frame reached the graph, and the wheel steers
    # it from its first steps (the column leaves exactly 0 with the device's first period)
    assert _stamp_s(first) >= min(_stamp_s(m) for m in steer)
    assert any(s.steer_wheel_angle_rad > 0.0 for s in states if s.tick <= 20)


STEP_NM, STEP_AT_S, STEP_UNTIL_S = 0.5, 1.0, 4.0
X_SS = STEP_NM / K_COL


def _on_wire(values: np.ndarray, role: str) -> np.ndarray:
    """The wheel frames' `role` values as the bridge decodes them (DBC resolution)."""
    proto = protocol()
    enc = {'angle': 0.0, 'rate': 0.0, 'motor_torque': 0.0}
    return np.array([proto.decode(0x100, proto.encode('wheel', {**enc, role: float(v)}).data)
                     .values[role] for v in values])


def _torque_step(probe, channel: str, **bridge_params) -> dict:
    """A hand-torque step on a fresh bridge and device; runs until STEP_UNTIL_S of device
    time and for 1 s after the column guard tripped, if it did. The device's trace, what
    vehicle_state / torque_demand the probe saw, and the bridge's guard."""
    states = probe.collect(VehicleState, 'vehicle_state', SENSOR)
    demands = probe.collect(TorqueDemand, 'torque_demand', SENSOR)
    br = bridge(probe, channel, **bridge_params)
    em = emulator(probe, channel, hand_mode='torque', hand_profile='step',
                  hand_amplitude=STEP_NM, hand_start_s=STEP_AT_S, column_inertia_kgm2=J)
    em.device.record()
    trip = {}

    def done() -> bool:
        t = em.device.snapshot()['t_s']
        if br.bridge.counts['guard_trips'] and 't_s' not in trip:
            trip['t_s'] = t
        return t > STEP_UNTIL_S or ('t_s' in trip and t > trip['t_s'] + 1.0)
    try:
        probe.spin_until(done, 120.0, f'{STEP_UNTIL_S} s of device time')
        guard = br.bridge.diagnostics()[2]
    finally:
        _remove(probe, em)
        _remove(probe, br)
    return {'trace': em.device.trace(), 'states': list(states), 'demands': list(demands),
            'guard': guard, 'trip_s': trip.get('t_s')}


def _assert_the_force_feedback_is_the_columns_spring_and_damper(run: dict) -> None:
    """Each torque_demand is -(K_col d + lambda_col d') of a wheel frame the device sent:
    its state's angle d, with that frame's rate (exact on the wire, however late)."""
    tr = run['trace']
    rates_of: dict[float, set[float]] = collections.defaultdict(set)
    for a, r in zip(_on_wire(tr['angle_rad'], 'angle'), _on_wire(tr['rate_radps'], 'rate')):
        rates_of[a].add(r)
    torque_at = {_stamp_s(m): m.column_torque_nm for m in run['demands']}
    pairs = [(s.steer_wheel_angle_rad, torque_at[_stamp_s(s)]) for s in run['states']
             if _stamp_s(s) in torque_at and s.steer_wheel_angle_rad in rates_of]
    assert len(pairs) > 200, 'too few vehicle states paired with their torque_demand'
    wrong = [(d, t) for d, t in pairs
             if not any(abs(t + K_COL * d + LAMBDA_COL * r) < 1e-9 for r in rates_of[d])]
    assert wrong == []


def test_torque_step_moves_the_column_as_its_closed_loop_dynamics_say(nodes, probe):
    """Hand torque step T; the vehicle's force feedback -(K_col d + lambda_col d') comes back
    over CAN. Whatever the host's load, each demand is that law of the wheel's own state.
    If the loop's delay (CAN, ROS, this host's scheduling) went beyond its stability margin
    the column guard cut the motor (issue 9: the column ran away to -5.5 rad instead) and
    keeps it cut; with the loop well within its margin the column settles at T / K_col.
    The closed-form response in real time is measured by bench/can_step_response.py."""
    _running_vehicle(nodes, probe)
    run = _torque_step(probe, new_channel())
    _assert_the_force_feedback_is_the_columns_spring_and_damper(run)
    tr = run['trace']
    t, angle, torque = tr['t_s'] - STEP_AT_S, tr['angle_rad'], tr['motor_torque_nm']
    on = (t >= 0.0) & (t <= STEP_UNTIL_S - STEP_AT_S)
    delay_s = fit_loop_delay_s(t[on], angle[on], tr['rate_radps'][on], torque[on],
                               stiffness_nm_per_rad=K_COL, damping_nms_per_rad=LAMBDA_COL)
    print(f'loop delay {delay_s * 1e3:.0f} ms, guard trip at {run["trip_s"]} s')
    if run['trip_s'] is not None:                    # beyond the margin: cut, and held
        assert run['guard']['guard_trips'] >= 1 and run['guard']['guard_cut']
        assert run['guard']['guard_generated_j'] > 0.25  # the motor, not the hand, gave it
        assert np.all(torque[tr['t_s'] > run['trip_s'] + 0.5] == 0.0)
    elif delay_s <= 0.03 and run['guard'].get('torque_timeouts', 0) == 0:
        # well within the margin, and no torque-watchdog cut: the closed loop settles at
        # T / K_col. When the bridge's watchdog cut the motor for a demand > 20 ms late (as a
        # rig's does) the column runs free under the hand for that while (seen: steady state
        # 0.121 vs 0.109 on a quiet machine, a peak of 0.48 rad beside a CPU hog); then only
        # the law of every demand, asserted above, holds.
        assert np.max(np.abs(angle[on])) < 3.0 * X_SS
        assert np.mean(angle[on & (t > 1.5)]) == pytest.approx(X_SS, rel=0.1)


class DelayLine:
    """torque_demand_raw -> torque_demand `delay_s` later: a loop delay, injected."""

    def __init__(self, probe, delay_s: float) -> None:
        self.delay_s = delay_s
        self._queue: collections.deque[tuple[float, TorqueDemand]] = collections.deque()
        self._pub = probe.node.create_publisher(TorqueDemand, 'torque_demand', SENSOR)
        probe.node.create_subscription(TorqueDemand, 'torque_demand_raw', self._in, SENSOR)
        probe.node.create_timer(0.002, self._out)

    def _in(self, msg: TorqueDemand) -> None:
        self._queue.append((time.monotonic() + self.delay_s, msg))

    def _out(self) -> None:
        now = time.monotonic()
        while self._queue and self._queue[0][0] <= now:
            self._pub.publish(self._queue.popleft()[1])


def test_a_force_feedback_delayed_beyond_its_stability_margin_is_cut(nodes, probe):
    """The runaway of issue 9, made certain: 150 ms between the vehicle's torque_demand and
    the bridge, three times the margin lambda_col / K_col = 50 ms (this host can only add
    to it). The delayed spring pumps energy into the column; the bridge's column guard must
    cut the torque, count it on /diagnostics and keep it cut while the demand flows."""
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    _running_vehicle(nodes, probe, 'human', '-r', 'torque_demand:=torque_demand_raw')
    DelayLine(probe, 0.15)
    # the subject is the guard: a gap in the delayed demand must not re-arm it
    run = _torque_step(probe, new_channel(), torque_timeout_s=0.5)
    assert run['trip_s'] is not None, 'the guard never cut the unstable loop'
    assert run['guard']['guard_trips'] == 1 and run['guard']['guard_cut']
    assert run['guard']['guard_generated_j'] > 0.25
    tr = run['trace']
    assert np.all(tr['motor_torque_nm'][tr['t_s'] > run['trip_s'] + 0.5] == 0.0)
    probe.spin_until(lambda: diag_value(diags, 'can_bridge', 'guard_trips') >= 1, 10.0,
                     'the trip on /diagnostics')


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
        # only states after 0.5 s of recorded frames: a loaded bridge may still be
        # forwarding the few frames sent before record() (a sine revisits their angles, so
        # one could pass for a recorded one and the states after it would not be)
        probe.spin_until(lambda: em.device.trace()['t_s'].size >= 250, 10.0,
                         '0.5 s of recorded wheel frames')
        n = len(states)
        probe.spin_until(lambda: sum(not s.steer_input_stale for s in states[n:]) > 600, 60.0,
                         '600 fresh states')
    finally:
        _remove(probe, em)
        _remove(probe, br)
    on_wire = set(_on_wire(em.device.trace()['angle_rad'], 'angle'))   # what frames carried
    fresh = [s for s in states[n:] if not s.steer_input_stale]
    fresh = fresh[next(i for i, s in enumerate(fresh) if s.steer_wheel_angle_rad in on_wire):]
    assert len(fresh) > 500
    off = [(i, s.steer_wheel_angle_rad) for i, s in enumerate(fresh)
           if s.steer_wheel_angle_rad not in on_wire]
    assert not off, f'{len(off)} of {len(fresh)} states with an angle no frame carried: {off[:5]}'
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
    # 100 Hz frames: the refused ones must not starve a loaded vehicle of its timer ticks
    em = emulator(probe, channel, hand_mode='angle', hand_profile='step', hand_amplitude=0.3,
                  hand_integral_nm_per_rads=400.0, rate_hz=100.0)
    try:
        probe.spin_until(lambda: diag_value(diags, 'vehicle_dynamics', 'refused_steer') > 100,
                         60.0, 'the wheel refused and counted')
        n = len(states)
        probe.spin_until(lambda: len(states) > n + 200, 60.0, '200 states')
        assert {s.steer_wheel_angle_rad for s in states[n:]} == {-0.1}   # virtual only
        assert diag(diags, 'vehicle_dynamics')[0] == 1                  # WARN
        client = probe.node.create_client(SelectSteeringSource, 'select_steering_source')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(SelectSteeringSource.Request(
            source=SteerCommand.SOURCE_HUMAN))
        probe.spin_until(future.done, 10.0, 'the service')
        assert future.result().success
        # the vehicle holds -0.1 until the wheel's next frame; from then on the wheel only
        probe.spin_until(lambda: states[-1].steer_wheel_angle_rad != -0.1, 30.0,
                         'the wheel steering')
        n = len(states) - 1
        refused = diag_value(diags, 'vehicle_dynamics', 'refused_steer')
        probe.spin_until(lambda: len(states) > n + 600, 60.0, '600 states')
        probe.spin_until(lambda: diag_value(diags, 'vehicle_dynamics', 'refused_steer')
                         > refused + 20, 30.0, 'the virtual source refused and counted')
        human = [s.steer_wheel_angle_rad for s in states[n:]]
        assert -0.1 not in human                                        # never mixed
        assert np.mean(human) == pytest.approx(0.3, abs=0.01)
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
        n = len(states)
        probe.spin_until(lambda: any(s.steer_input_stale for s in states[n:]), 10.0,
                         'the vehicle flagging the silent wheel')
        # frames still queued on the way (a loaded host) may refresh it briefly; then it holds
        probe.spin_until(lambda: len(states) > n + 200
                         and all(s.steer_input_stale for s in states[-200:]), 60.0,
                         '200 states in a row flagged stale')
        held = states[-200:]
        assert len({s.steer_wheel_angle_rad for s in held}) == 1        # holds the last one
        plan.unplugged = False
        probe.spin_until(lambda: not states[-1].steer_input_stale, 10.0, 'recovery')
    finally:
        _remove(probe, em)
        _remove(probe, br)
