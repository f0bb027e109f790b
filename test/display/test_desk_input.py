# SPDX-License-Identifier: Apache-2.0
"""Desk mode (display.desk_input): injected window events -> wheel angle and pedal samples."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from driver_sim.display.desk_input import (
    DeskEvent,
    DeskInput,
    DeskInputPublisher,
    DeskParams,
    InputSampler,
)
from driver_sim.errors import ConfigError

W = 1280.0
E, P, R = DeskEvent.pointer, DeskEvent.press, DeskEvent.release


def run(desk: DeskInput, frames: dict[float, list[DeskEvent]], t_end: float,
        rate_hz: float = 100.0):
    """Feed each frame at its time and sample at `rate_hz` in between, in time order."""
    times = np.round(np.arange(0.0, t_end + 1e-9, 1.0 / rate_hz), 9)
    out, pending = [], sorted(frames.items())
    for t in times:
        while pending and pending[0][0] <= t:
            ft, events = pending.pop(0)
            desk.feed(events, ft)
        out.append(desk.sample(float(t)))
    return times, out


@pytest.mark.parametrize('x, expected', [
    (0.0, math.pi / 2), (W / 2, 0.0), (W / 4, math.pi / 4), (3 * W / 4, -math.pi / 4),
    (W - 1.0, -math.pi / 2 * (1 - 2 / W)), (-50.0, math.pi / 2), (W + 50.0, -math.pi / 2)])
def test_pointer_x_maps_linearly_to_the_wheel_angle_positive_left(x, expected):
    desk = DeskInput()
    desk.feed([E(x, W)], 0.0)
    assert desk.sample(0.0).steer_rad == pytest.approx(expected, abs=1e-12)


def test_range_and_inversion_are_parameters():
    desk = DeskInput(DeskParams(max_steer_rad=3.0, invert_steer=True))
    desk.feed([E(0.0, 800.0)], 0.0)
    assert desk.sample(0.0).steer_rad == pytest.approx(-3.0)
    desk.feed([E(600.0, 800.0)], 0.01)
    assert desk.sample(0.01).steer_rad == pytest.approx(1.5)


def test_a_mouse_sweep_at_60_hz_frames_gives_angles_and_rates_at_the_sample_instants():
    desk = DeskInput()
    # frames at 60 Hz: the pointer sweeps from the centre to the left edge in 0.5 s
    frames = {round(k / 60, 9): [E(W / 2 * (1 - k / 30), W)] for k in range(0, 31)}
    times, out = run(desk, frames, 0.6, rate_hz=200.0)
    for t, s in zip(times, out):
        k = min(math.floor(t * 60 + 1e-9), 30)      # the newest frame at or before t
        assert s.steer_rad == pytest.approx(math.pi / 2 * k / 30, abs=1e-12), t
    angles = np.array([s.steer_rad for s in out])
    rates = np.array([s.steer_rate_radps for s in out])
    assert np.allclose(rates[1:], np.diff(angles) * 200.0)
    assert rates[0] == 0.0
    # the mean rate over the sweep is pi/2 per 0.5 s
    sweep = (times > 0.0) & (times <= 0.5)
    assert rates[sweep].mean() == pytest.approx(math.pi, rel=0.05)


def test_holding_a_throttle_key_ramps_the_throttle_at_its_rates():
    desk = DeskInput()                               # rise 1/s, fall 2/s
    times, out = run(desk, {0.0: [], 0.1: [P('w', 0.1)], 0.3: [], 0.6: [R('w', 0.6)],
                            0.9: [], 1.2: []}, 1.2)
    for t, s in zip(times, out):
        if t <= 0.1:
            want = 0.0
        elif t <= 0.6:
            want = t - 0.1
        else:
            want = max(0.0, 0.5 - 2.0 * (t - 0.6))
        assert s.throttle_ratio == pytest.approx(want, abs=1e-9), t
        assert s.brake_ratio == 0.0


def test_the_throttle_saturates_at_1_and_events_between_samples_count_exactly():
    desk = DeskInput(DeskParams(throttle_rise_per_s=4.0, throttle_fall_per_s=4.0))
    # pressed at 0.0123 s, released at 0.4567 s: events between the 10 ms samples
    times, out = run(desk, {0.02: [P('arrow_up', 0.0123)], 0.46: [R('arrow_up', 0.4567)],
                            0.8: []}, 0.8)
    for t, s in zip(times, out):
        if t < 0.0123:
            want = 0.0
        elif t < 0.4567:
            want = min(1.0, 4.0 * (t - 0.0123))
        else:
            want = max(0.0, 1.0 - 4.0 * (t - 0.4567))
        assert s.throttle_ratio == pytest.approx(want, abs=1e-9), t


def test_mouse_buttons_work_the_pedals_and_both_can_be_held():
    desk = DeskInput()                               # brake rise 2/s, fall 4/s
    times, out = run(desk, {0.0: [P('mouse3', 0.0), P('mouse1', 0.0)],
                            0.25: [R('mouse3', 0.25)], 0.5: [R('mouse1', 0.5)],
                            1.0: []}, 1.0)
    s = {round(float(t), 2): x for t, x in zip(times, out)}
    assert s[0.25].brake_ratio == pytest.approx(0.5)
    assert s[0.25].throttle_ratio == pytest.approx(0.25)
    assert s[0.3].brake_ratio == pytest.approx(0.3)
    assert s[0.5].brake_ratio == 0.0
    assert s[0.5].throttle_ratio == pytest.approx(0.5)
    assert s[0.75].throttle_ratio == 0.0


def test_unbound_buttons_do_nothing_and_names_are_parameters():
    desk = DeskInput(DeskParams(throttle_buttons='space', brake_buttons='b'))
    desk.feed([P('w', 0.0), P('arrow_down', 0.0)], 0.0)
    s = desk.sample(0.5)
    assert (s.throttle_ratio, s.brake_ratio) == (0.0, 0.0)
    desk.feed([P('space', 0.5), P('b', 0.5)], 0.5)
    s = desk.sample(0.6)
    assert s.throttle_ratio == pytest.approx(0.1) and s.brake_ratio == pytest.approx(0.2)


def test_an_event_older_than_the_last_sample_counts_from_that_sample():
    desk = DeskInput()
    desk.feed([], 0.0)
    assert desk.sample(0.2).throttle_ratio == 0.0
    desk.feed([P('w', 0.1)], 0.21)                 # arrived late: counts from 0.2
    assert desk.sample(0.3).throttle_ratio == pytest.approx(0.1)


def test_samples_are_stale_until_a_frame_came_and_after_frames_stop():
    desk = DeskInput(DeskParams(stale_after_s=0.25))
    assert desk.sample(0.0).stale
    desk.feed([E(100.0, W)], 0.1)
    assert not desk.sample(0.1).stale
    assert not desk.sample(0.35).stale
    stale = desk.sample(0.36)
    assert stale.stale and stale.steer_rad == pytest.approx(desk.steer_angle(100.0, W))
    desk.feed([], 0.4)
    assert not desk.sample(0.4).stale


def test_a_pointer_event_without_a_window_width_is_ignored():
    desk = DeskInput()
    desk.feed([E(100.0, W)], 0.0)
    desk.feed([E(0.0, 0.0), E(float('nan'), W)], 0.01)
    assert desk.sample(0.01).steer_rad == pytest.approx(desk.steer_angle(100.0, W))


def test_the_publisher_samples_on_its_own_thread_and_stops():
    got: list = []
    cond = threading.Condition()

    def publish(sample):
        with cond:
            got.append(sample)
            cond.notify_all()

    pub = DeskInputPublisher(DeskParams(rate_hz=200.0), publish)
    pub.on_frame([E(0.0, W), P('w')])
    pub.start()
    try:
        with cond:
            assert cond.wait_for(lambda: len(got) >= 30, timeout=30.0)
        pub.on_frame([E(W / 2, W)])
        n = len(got)
        with cond:
            assert cond.wait_for(lambda: len(got) >= n + 5, timeout=30.0)
    finally:
        pub.close()
    n = len(got)
    pub.close()
    assert len(got) == n                           # stopped
    t = np.array([s.t_s for s in got])
    assert np.all(np.diff(t) > 0.0)
    assert got[0].steer_rad == pytest.approx(math.pi / 2)
    assert got[-1].steer_rad == pytest.approx(0.0)
    assert got[-1].throttle_ratio > got[0].throttle_ratio
    assert pub.diagnostics()['input_samples'] == n
    assert pub.diagnostics()['input_errors'] == 0


def test_the_sampler_skips_and_counts_samples_after_a_stall_instead_of_a_burst():
    """On its own clock: waiting advances it; the 11th sample stalls it 100 ms (20 periods)."""
    now = [0.0]
    seen: list = []

    def wait(dt):
        now[0] += dt
        return False

    def source(t):
        if len(seen) == 10:
            now[0] += 0.1
        return DeskInput().sample(t)

    def publish(sample):
        seen.append(sample)
        if len(seen) == 40:
            sampler.stop()

    sampler = InputSampler(source, publish, 200.0, clock=lambda: now[0], wait=wait)
    sampler.run()
    t = np.array([s.t_s for s in seen])
    gaps = np.diff(t)
    assert np.allclose(gaps[:10], 0.005)
    assert gaps[10] == pytest.approx(0.1)          # the stall
    # the 19 periods missed meanwhile are skipped and counted, not sent in a burst
    assert sampler.overruns == 19
    assert np.all(gaps > 0.004)
    assert np.allclose(gaps[11:], 0.005)          # then on time again


def test_an_error_in_publish_is_counted_and_the_loop_goes_on():
    calls = []

    def publish(sample):
        calls.append(sample)
        if len(calls) == 2:
            raise RuntimeError('publisher gone')

    sampler = InputSampler(DeskInput().sample, publish, 100.0)
    for k in range(4):
        sampler.tick(k * 0.01)
    assert sampler.samples == 3 and sampler.errors == 1
    assert 'publisher gone' in sampler.last_error


@pytest.mark.parametrize('kwargs, match', [
    ({'rate_hz': 50.0}, 'rate_hz must be in \\[100, 1000\\]'),
    ({'max_steer_rad': 0.0}, 'max_steer_rad must be > 0'),
    ({'throttle_buttons': 'w mouse1', 'brake_buttons': 's mouse1'}, 'mouse1 work both'),
    ({'brake_buttons': ''}, 'one button'),
])
def test_bad_desk_parameters_are_refused_by_name(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        DeskParams(**kwargs)


def test_the_buttons_to_bind_are_listed():
    assert DeskParams().buttons == ('arrow_up', 'w', 'mouse1', 'arrow_down', 's', 'mouse3')


def test_an_unknown_event_kind_is_refused():
    with pytest.raises(ConfigError, match='pointer, press or release'):
        DeskEvent('wheel')
