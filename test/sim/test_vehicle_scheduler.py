# SPDX-License-Identifier: Apache-2.0
"""When the vehicle steps: lock-step gating, real-time catch-up, arbitration (no ROS)."""

from __future__ import annotations

import math

import pytest

from driver_sim.core.road_generators import straight_road
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
from driver_sim.errors import ConfigError
from driver_sim.sim.lockstep import LockStepGate
from driver_sim.sim.vehicle_loop import TrialSetup, VehicleLoop
from driver_sim.sim.vehicle_scheduler import SchedulerParams, VehicleScheduler

H, T = 0.002, 0.05          # 500 Hz integration, 20 Hz driver: 25 steps per instant
ROAD = straight_road(2000.0, 3.5)


def _scheduler(**kw) -> VehicleScheduler:
    lockstep = kw.pop('lockstep', True)
    gate = LockStepGate(('virtual_driver', 'recorder') if lockstep else (),
                        ('recorder',) if lockstep else ())
    params = SchedulerParams(lockstep=lockstep, auto_start=False, state_every=5, **kw)
    return VehicleScheduler(VehicleLoop(DEFAULT_VEHICLE, H, T), gate, params)


def _start(s: VehicleScheduler, *, speed: float = 20.0, duration: float = 1.0) -> list:
    out = s.on_road(0, ROAD, now_s=0.0)
    out += s.on_trial('start', TrialSetup(0, 10.0, speed, 20.0, duration), now_s=0.0)
    for node in ('virtual_driver', 'recorder'):
        out += s.on_ack(node, 0, 0, 'ready', now_s=0.0)
    return out


def test_lock_step_waits_for_the_steer_of_each_instant_and_the_acks():
    s = _scheduler()
    out = _start(s)
    assert [o.tick.tick for o in out] == [0]                 # waits for the steer of t0
    assert out[0].sampled and out[0].state and not out[0].stale
    assert s.on_steer('virtual', 0.1, 0.0, stamp_s=10.0 + T, stale=False, now_s=0.0) == []
    out = s.on_steer('virtual', 0.1, 0.0, stamp_s=10.0, stale=False, now_s=0.0)
    assert [o.tick.tick for o in out] == list(range(1, 26))  # one driver period
    assert [o.tick.tick for o in out if o.state] == [5, 10, 15, 20, 25]
    assert out[-1].sampled and out[-1].tick.steer_rad == 0.1
    # the recorder has not acknowledged tick 0 yet: instant 25 is published, 26 waits
    out = s.on_steer('virtual', 0.2, 0.0, stamp_s=10.0 + T, stale=False, now_s=0.0)
    assert out == []
    out = s.on_ack('recorder', 0, 0, 'step', now_s=0.0)
    assert [o.tick.tick for o in out] == list(range(26, 51))


def test_lock_step_free_speed_also_waits_for_the_pedals():
    s = _scheduler(await_pedals=True)
    _start(s, speed=0.0)
    assert s.on_steer('virtual', 0.0, 0.0, stamp_s=10.0, stale=False, now_s=0.0) == []
    out = s.on_pedals(1.0, 0.0, stamp_s=10.0, stale=False, now_s=0.0)
    assert len(out) == 25 and out[-1].tick.throttle == 1.0
    assert out[-1].tick.state[5] > 20.0                      # the throttle took effect


def test_a_second_source_is_refused_and_counted():
    s = _scheduler()
    _start(s)
    assert s.on_steer('human', 0.5, 0.0, stamp_s=10.0, stale=False, now_s=0.0) is None
    assert s.stats['refused_steer'] == 1
    s.select_source('human')
    assert s.on_steer('virtual', 0.5, 0.0, stamp_s=10.0, stale=False, now_s=0.0) is None
    with pytest.raises(ConfigError, match="unknown steering source 'wheel'"):
        s.select_source('wheel')


def test_real_time_runs_the_due_steps_and_counts_overruns():
    s = _scheduler(lockstep=False, source='virtual', tick_on_input=False)
    assert _start(s) == []                     # tick 0 comes at the next timer callback
    (first,) = s.on_timer(100.0)
    assert first.tick.tick == 0 and first.tick.t_s == 100.0 and first.stale
    s.on_steer('virtual', 0.1, 0.0, stamp_s=0.0, stale=False, now_s=100.0)
    out = s.on_timer(100.0 + 1.5 * H)          # half a step after the tick-1 boundary ...
    assert [o.tick.tick for o in out] == [1, 2] and s.stats['overruns'] == 1
    assert not out[-1].stale                   # input 3 ms old, timeout 120 ms
    out = s.on_timer(100.0 + 0.5)              # a 0.5 s stall: at most 50 steps replayed
    assert len(out) == 50 and out[-1].stale and s.stats['overruns'] == 2


def test_a_human_wheel_frame_runs_its_step_at_once():
    s = _scheduler(lockstep=False, source='human')
    _start(s)
    s.on_steer('human', 0.0, 0.0, stamp_s=0.0, stale=False, now_s=100.0 - 0.5 * H)
    (first,) = s.on_timer(100.0)
    out = s.on_steer('human', 0.3, 0.0, stamp_s=0.0, stale=False, now_s=100.0 + 0.4 * H)
    assert [o.tick.tick for o in out] == [1] and out[0].tick.steer_rad == 0.3
    # while frames flow the timer stays one step behind them
    assert s.on_timer(100.0 + 1.5 * H) == []


def test_every_wheel_frame_gets_a_step_of_its_own_whatever_its_phase():
    """The wheel's 500 Hz clocks the loop: frames jittering across a step boundary (the
    two clocks drift in phase) each run one step with their angle at once, so no frame is
    superseded by the next before a state carried it; the timer takes none of their steps
    and the vehicle never runs more than two steps ahead of the wall clock."""
    s = _scheduler(lockstep=False, source='human')
    _start(s)
    s.on_steer('human', 0.0, 0.0, stamp_s=0.0, stale=False, now_s=100.0 - 0.5 * H)
    (first,) = s.on_timer(100.0)
    jitter = [0.03, -0.02, 0.01, -0.03, 0.02, -0.01] * 5
    for k, j in enumerate(jitter, start=1):          # frame k near the end of step k
        now = 100.0 + (k - 0.02 + j) * H
        out = s.on_steer('human', 0.01 * k, 0.0, stamp_s=0.0, stale=False, now_s=now)
        assert out, f'frame {k} ran no step'
        assert out[-1].tick.steer_rad == pytest.approx(0.01 * k)
        assert out[-1].tick.t_s - now <= 2.0 * H
        assert s.on_timer(now + 0.5 * H) == []       # the frames own the steps
    assert 1 <= s.loop.tick_index - math.floor((now - 100.0) / H) <= 2   # with the wall


def test_a_burst_of_queued_frames_does_not_run_the_vehicle_ahead_and_the_timer_falls_back():
    s = _scheduler(lockstep=False, source='human')
    _start(s)
    s.on_steer('human', 0.0, 0.0, stamp_s=0.0, stale=False, now_s=100.0 - 0.5 * H)
    s.on_timer(100.0)
    now = 100.0 + 10.3 * H                           # 10 frames arrive at once, late
    steps = [len(s.on_steer('human', 0.01 * k, 0.0, stamp_s=0.0, stale=False, now_s=now))
             for k in range(10)]
    assert steps[0] == 11 and steps[1] == 1 and sum(steps[2:]) == 0   # up to tick 12
    assert s.loop.tick_index == 12 and s.loop.steer_rad == pytest.approx(0.09)   # held
    # the frames stop: after two steps without one the timer keeps real time
    assert s.on_timer(now + 1.5 * H) == []           # still at most 2 steps ahead
    out = s.on_timer(100.0 + 14.4 * H)
    assert [o.tick.tick for o in out] == [13, 14]


def test_a_human_steered_real_time_trial_waits_for_a_live_wheel():
    """The CAN nodes start last: no trial may begin on a wheel that is not yet sending."""
    s = _scheduler(lockstep=False, source='human')
    assert _start(s) == [] and s.on_timer(100.0) == []
    assert s.waiting_for == ('steer_cmd from the human wheel',) and s.stats['trials'] == 0
    # a stale-flagged command (the bridge lost the wheel) and another source do not count
    assert s.on_steer('human', 0.1, 0.0, stamp_s=0.0, stale=True, now_s=100.1) == []
    assert s.on_steer('virtual', 0.1, 0.0, stamp_s=0.0, stale=False, now_s=100.1) is None
    assert s.on_timer(100.2) == []
    assert s.on_steer('human', 0.2, 0.0, stamp_s=0.0, stale=False, now_s=100.3) == []
    assert s.waiting_for == ()
    (first,) = s.on_timer(100.3 + 0.5 * H)        # tick 0 at the next timer callback
    assert first.tick.tick == 0 and not first.stale and s.stats['trials'] == 1
    out = s.on_steer('human', 0.2, 0.0, stamp_s=0.0, stale=False, now_s=100.3 + 1.4 * H)
    assert [o.tick.tick for o in out] == [1] and out[0].tick.steer_rad == 0.2


def test_the_wheel_angle_a_trial_started_on_steers_its_first_steps():
    """Not the loop's reset 0: without another frame the timer's step 1 holds the wheel's."""
    s = _scheduler(lockstep=False, source='human')
    _start(s)
    s.on_steer('human', 0.2, 0.1, stamp_s=0.0, stale=False, now_s=100.3)
    (first,) = s.on_timer(100.3 + 0.5 * H)
    out = s.on_timer(100.3 + 2.5 * H)              # the frames stopped: the timer steps
    assert first.tick.tick == 0 and out[0].tick.tick == 1
    assert [o.tick.steer_rad for o in out] == [0.2] * len(out)
    assert s.loop.steer_rate_radps == 0.1


def test_a_wheel_silent_longer_than_its_timeout_holds_the_start():
    s = _scheduler(lockstep=False, source='human')
    s.on_steer('human', 0.0, 0.0, stamp_s=0.0, stale=False, now_s=99.0)   # then silent
    s.on_road(0, ROAD, now_s=100.0)
    s.on_trial('start', TrialSetup(0, 0.0, 20.0, 20.0, 1.0), now_s=100.0)
    assert s.on_timer(100.0 + 0.5 * H) == [] and s.stats['trials'] == 0
    assert s.waiting_for == ('steer_cmd from the human wheel',)
    s.on_steer('human', 0.0, 0.0, stamp_s=0.0, stale=False, now_s=100.5)
    assert s.waiting_for == ()
    assert [o.tick.tick for o in s.on_timer(100.5 + 0.5 * H)] == [0]


def test_without_await_wheel_a_human_trial_starts_on_a_silent_wheel():
    s = _scheduler(lockstep=False, source='human', await_wheel=False)
    _start(s)
    (first,) = s.on_timer(100.0)
    assert first.tick.tick == 0 and first.stale


def test_the_trial_ends_on_its_last_tick_and_on_an_end_event():
    s = _scheduler()
    _start(s, duration=T)
    out = s.on_steer('virtual', 0.0, 0.0, stamp_s=10.0, stale=False, now_s=0.0)
    assert out[-1].tick.done and out[-1].sampled and not s.loop.running
    s2 = _scheduler()
    _start(s2)
    s2.on_trial('end', TrialSetup(0, 0.0, 0.0, 0.0, 0.0), now_s=0.0)
    assert s2.on_steer('virtual', 0.0, 0.0, stamp_s=10.0, stale=False, now_s=0.0) == []


def test_state_decimation_must_divide_the_driver_period():
    with pytest.raises(ConfigError, match=r'state_every_ticks \(7\) must divide the 25'):
        VehicleScheduler(VehicleLoop(DEFAULT_VEHICLE, H, T), LockStepGate(()),
                         SchedulerParams(state_every=7))
    with pytest.raises(ConfigError, match="steer_source must be one of"):
        SchedulerParams(source='joystick')


def test_a_free_speed_trial_ends_at_the_first_instant_within_1_m_of_the_road_end():
    """As ``simulate_free_speed`` stops: S_p0 (eq. 3.29) >= end - ROAD_END_MARGIN_M."""
    loop = VehicleLoop(DEFAULT_VEHICLE, H, T)
    road = straight_road(100.0, 3.5)
    ticks = [loop.start(TrialSetup(0, 0.0, 0.0, 20.0, 0.0), road)]
    while loop.running:
        ticks.append(loop.tick())
    last = ticks[-1]
    assert last.done and last.sample and not any(t.done for t in ticks[:-1])
    x_prev = ticks[-1 - loop.steps_per_sample].state[0]      # the instant before
    assert x_prev < road.s_m[-1] - 1.0 <= last.state[0]
    assert last.state[0] < road.s_m[-1] - 1.0 + 20.0 * T     # within one driver period


def test_a_fixed_speed_trial_runs_its_duration_past_the_road_end():
    loop = VehicleLoop(DEFAULT_VEHICLE, H, T)
    loop.start(TrialSetup(0, 0.0, 20.0, 20.0, 10.0), straight_road(100.0, 3.5))
    n = 0
    while loop.running:
        n += 1
        last = loop.tick()
    assert last.done and n == 5000 and last.state[0] == pytest.approx(200.0)


def test_a_trial_waits_for_the_vehicles_streams_to_be_matched():
    s = _scheduler()
    s.streams_matched = False
    assert _start(s) == []
    assert s.waiting_for == ('its streams to be matched',)
    out = s.on_streams_matched(now_s=0.0)
    assert [o.tick.tick for o in out] == [0] and s.waiting_for == ()


def test_a_stalled_lock_step_names_the_node_it_waits_for():
    s = _scheduler()
    _start(s)
    assert s.blocked_on() == (('virtual_driver', 'steer_cmd of t = 10.000 s'),)
    s.on_steer('virtual', 0.1, 0.0, stamp_s=10.0, stale=False, now_s=0.0)
    s.on_steer('virtual', 0.1, 0.0, stamp_s=10.0 + T, stale=False, now_s=0.0)
    assert s.blocked_on() == (('recorder', 'step acknowledgement of tick 0'),)
    s.on_ack('recorder', 0, 0, 'step', now_s=0.0)
    assert s.blocked_on() == (('virtual_driver', 'steer_cmd of t = 10.100 s'),)


def test_the_recorder_waiting_for_the_monitors_stream_is_not_the_one_named():
    gate = LockStepGate(('lateral_error_monitor', 'recorder'),
                        ('lateral_error_monitor', 'recorder'))
    s = VehicleScheduler(VehicleLoop(DEFAULT_VEHICLE, H, T), gate,
                         SchedulerParams(lockstep=True, auto_start=False, state_every=5))
    s.on_road(0, ROAD, now_s=0.0)
    s.on_trial('start', TrialSetup(0, 10.0, 20.0, 20.0, 1.0), now_s=0.0)
    for node in ('lateral_error_monitor', 'recorder'):
        s.on_ack(node, 0, 0, 'ready', now_s=0.0)
    s.on_steer('virtual', 0.1, 0.0, stamp_s=10.0, stale=False, now_s=0.0)
    s.on_steer('virtual', 0.1, 0.0, stamp_s=10.0 + T, stale=False, now_s=0.0)
    # neither acknowledged tick 0: the recorder records the monitor's lateral_error
    assert [n for n, _ in s.blocked_on()] == ['lateral_error_monitor']
    s.on_ack('lateral_error_monitor', 0, 0, 'step', now_s=0.0)
    assert [n for n, _ in s.blocked_on()] == ['recorder']


def test_a_standalone_trial_starts_on_its_road_lock_step_at_1_s_real_time_now():
    """auto_start (the launch file's graph, no runner): the road starts the trial. Lock-step
    owns the simulated clock: t0 = 1 s, not the wall time the node passes as now."""
    loop = VehicleLoop(DEFAULT_VEHICLE, H, T)
    s = VehicleScheduler(loop, LockStepGate((), ('recorder',)),
                         SchedulerParams(lockstep=True, auto_start=True, state_every=5))
    (first,) = s.on_road(0, ROAD, now_s=1.8e9)
    assert first.tick.tick == 0 and first.tick.t_s == 1.0
    rt = VehicleScheduler(VehicleLoop(DEFAULT_VEHICLE, H, T), LockStepGate((), ()),
                          SchedulerParams(lockstep=False, auto_start=True, state_every=1,
                                          source='virtual', tick_on_input=False))
    assert rt.on_road(0, ROAD, now_s=100.0) == []
    (tick0,) = rt.on_timer(100.0)
    assert tick0.tick.t_s == 100.0
