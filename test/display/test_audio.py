# SPDX-License-Identifier: Apache-2.0
"""The speed tone and the lane buzzer (display.audio), read back by FFT (sound_analysis)."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from sound_analysis import band_fraction, buzzer_present, peak_hz, windows

from driver_sim.display.audio import SoundParams, SoundSynth, tone_hz
from driver_sim.errors import ConfigError

FS = 48000
BLOCK = 480                      # 10 ms, the audio callback's block


def drive(synth: SoundSynth, speed, out, duration_s: float, block: int = BLOCK):
    """Render `duration_s` in blocks; before each, set the state of the block's start time
    (speed(t), out(t)), as the display thread would have set it by then."""
    blocks = []
    for k in range(int(round(duration_s * FS / block))):
        t = k * block / FS
        synth.set_state(speed_mps=speed(t), out_of_lane=out(t))
        blocks.append(synth.render(block))
    return np.concatenate(blocks)


@pytest.mark.parametrize('speed_mps', [5.0, 13.3, 20.0, 40.0, 65.0])
def test_the_tone_peaks_at_the_speed_frequency_within_1_percent(speed_mps):
    p = SoundParams()
    x = drive(SoundSynth(p), lambda t: speed_mps, lambda t: False, 1.0)
    expected = p.base_hz + p.hz_per_mps * speed_mps
    assert tone_hz(p, speed_mps) == pytest.approx(expected)
    peaks = [peak_hz(seg, FS) for t, seg in windows(x, FS, 0.1, 0.05)]
    assert len(peaks) >= 15
    err = np.max(np.abs(np.array(peaks) / expected - 1.0))
    assert err < 0.01, (expected, peaks)
    assert not any(buzzer_present(seg, FS) for _t, seg in windows(x, FS, 0.1, 0.05))


def test_the_tone_follows_a_speed_ramp_and_is_strictly_proportional_with_base_0():
    p = SoundParams(base_hz=0.0, hz_per_mps=10.0)
    speed = lambda t: 10.0 + 20.0 * t                  # noqa: E731  10 -> 50 m/s in 2 s
    x = drive(SoundSynth(p), speed, lambda t: False, 2.0)
    for t, seg in windows(x, FS, 0.1, 0.1):
        # a block's frequency reaches its target at the block's end: 1 block (10 ms) late
        expected = 10.0 * speed(t - BLOCK / FS)
        assert peak_hz(seg, FS) == pytest.approx(expected, rel=0.01), t


def test_the_waveform_has_no_discontinuity_when_the_speed_changes():
    p = SoundParams(buzzer_level=0.0)
    rng = np.random.default_rng(3)
    steps = rng.uniform(0.0, 65.0, 60)              # a new speed every 3 blocks, up to 65
    x = drive(SoundSynth(p), lambda t: steps[int(t / 0.03) % 60], lambda t: False, 1.8)
    f_max = tone_hz(p, 65.0)
    w_max = 2.0 * np.pi * f_max / FS
    # a sine of amplitude A moves at most A w per sample; a phase reset jumps up to 2 A
    assert np.max(np.abs(np.diff(x))) <= p.tone_level * w_max * 1.001
    # and its second difference is at most A w^2 plus the frequency ramp's share
    # (A w dw, dw per sample): a frequency step at a block boundary breaks this bound
    dw = 2.0 * np.pi * (f_max - p.base_hz) / FS / BLOCK
    bound = p.tone_level * (w_max ** 2 + 2.0 * w_max * dw * BLOCK / BLOCK)
    assert np.max(np.abs(np.diff(x, 2))) <= bound * 1.01
    # the same stream in blocks of other lengths holds the same property
    x2 = drive(SoundSynth(p), lambda t: steps[int(t / 0.03) % 60], lambda t: False, 1.8,
               block=137)
    assert np.max(np.abs(np.diff(x2))) <= p.tone_level * w_max * 1.001


def test_a_naive_phase_reset_would_fail_the_continuity_bound():
    """The bound above can fail: a sine restarted at phase 0 each block breaks it."""
    p = SoundParams(buzzer_level=0.0)
    blocks = [p.tone_level * np.sin(2 * np.pi * tone_hz(p, u) * np.arange(BLOCK) / FS)
              for u in (20.0, 21.0, 22.0)]
    x = np.concatenate(blocks)
    w_max = 2.0 * np.pi * tone_hz(p, 65.0) / FS
    assert np.max(np.abs(np.diff(x))) > p.tone_level * w_max * 1.001


def _onsets(x: np.ndarray, length_s=0.01, hop_s=0.0025):
    """Centre times of the 10 ms windows holding the buzzer, and all window centres."""
    present, centres = [], []
    for t, seg in windows(x, FS, length_s, hop_s):
        centres.append(t)
        present.append(band_fraction(seg, FS) > 0.05)
    return np.array(centres), np.array(present)


def test_the_buzzer_sounds_exactly_while_out_of_lane_with_onset_within_20_ms():
    # out of lane over [0.5037, 1.5211) and [2.0113, 2.3307) s: not on block boundaries
    spans = [(0.5037, 1.5211), (2.0113, 2.3307)]
    out = lambda t: any(a <= t < b for a, b in spans)        # noqa: E731
    x = drive(SoundSynth(), lambda t: 20.0 + 5.0 * np.sin(t), out, 3.0)
    centres, present = _onsets(x)
    for a, b in spans:
        inside = (centres >= a) & (centres < b + 0.02)
        first = centres[inside & present][0]
        assert a <= first <= a + 0.020, (a, first)               # onset within 20 ms
        last = centres[inside & present][-1]
        assert last <= b + 0.020, (b, last)                      # gone within 20 ms
    # in the lane (beyond the 20 ms of onset and release, and a half window), never
    inlane = ~np.array([any(a - 0.005 <= t < b + 0.025 for a, b in spans) for t in centres])
    assert not present[inlane].any(), centres[inlane & present]
    # while out of the lane, present in >= 1/4 of the 100 ms windows (it is gated at 50 %)
    for a, b in spans:
        segs = [seg for t, seg in windows(x, FS, 0.1, 0.025) if a + 0.05 <= t <= b - 0.05]
        share = np.mean([buzzer_present(seg, FS) for seg in segs])
        assert share >= 0.25, (a, share)
    # and the tone goes on meanwhile
    for t, seg in windows(x, FS, 0.1, 0.1):
        expected = tone_hz(SoundParams(), 20.0 + 5.0 * np.sin(t))
        assert peak_hz(seg, FS, below_hz=650.0) == pytest.approx(expected, rel=0.01)


def test_the_buzzer_is_an_800_hz_square_gated_at_5_hz():
    p = SoundParams(tone_level=0.0)
    x = drive(SoundSynth(p), lambda t: 0.0, lambda t: True, 2.0)
    # the on halves: 100 ms bursts every 200 ms from the onset
    on = x[int(0.01 * FS):int(0.09 * FS)]
    assert peak_hz(on * np.hanning(len(on)), FS) == pytest.approx(800.0, rel=0.005)
    mag = np.abs(np.fft.rfft(on * np.hanning(len(on))))
    freqs = np.fft.rfftfreq(len(on), 1 / FS)
    third = mag[np.argmin(np.abs(freqs - 2400.0))] / mag[np.argmin(np.abs(freqs - 800.0))]
    assert third == pytest.approx(1.0 / 3.0, rel=0.05)           # odd harmonics: a square
    env = np.array([np.max(np.abs(x[k:k + 240])) for k in range(0, len(x) - 240, 240)])
    on_blocks = env > 0.5 * p.buzzer_level
    assert 0.45 < on_blocks.mean() < 0.55                          # 50 % duty
    edges = np.flatnonzero(np.diff(on_blocks.astype(int)) == 1)
    assert np.allclose(np.diff(edges) * 240 / FS, 0.2, atol=0.006)  # 5 Hz
    assert np.max(np.abs(x)) <= p.buzzer_level * 1.001
    # each burst ramps up and down over 2 ms (no click): half level at most in the 1 ms
    # after its start and before its end, full level in its middle
    ms = FS // 1000
    for k in range(10):
        start, end = k * FS // 5, k * FS // 5 + FS // 10
        assert np.max(np.abs(x[start:start + ms])) <= 0.55 * p.buzzer_level
        assert np.max(np.abs(x[end - ms:end + ms])) <= 0.55 * p.buzzer_level
        assert np.max(np.abs(x[start + 5 * ms:end - 5 * ms])) >= 0.95 * p.buzzer_level


def test_state_set_from_another_thread_while_rendering():
    synth = SoundSynth()
    stop = threading.Event()

    def setter():
        k = 0
        while not stop.is_set():
            synth.set_state(speed_mps=float(k % 65), out_of_lane=bool(k % 2))
            k += 1

    th = threading.Thread(target=setter)
    th.start()
    try:
        blocks = [synth.render(BLOCK) for _ in range(300)]
    finally:
        stop.set()
        th.join()
    x = np.concatenate(blocks)
    assert np.all(np.isfinite(x)) and np.max(np.abs(x)) <= 1.0
    assert synth.samples_rendered == 300 * BLOCK


@pytest.mark.parametrize('kwargs, match', [
    ({'tone_level': 0.8, 'buzzer_level': 0.5}, 'tone_level \\+ buzzer_level'),
    ({'hz_per_mps': 100.0, 'sample_rate_hz': 8000}, 'lower base_hz or hz_per_mps'),
    ({'buzzer_hz': 10.0}, 'buzzer_hz must be in'),
    ({'base_hz': float('nan')}, 'base_hz must be in'),
])
def test_bad_parameters_are_refused_by_name(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        SoundParams(**kwargs)


def test_render_refuses_an_empty_block():
    with pytest.raises(ConfigError, match='block length'):
        SoundSynth().render(0)


def test_set_state_returns_the_stream_position_where_the_change_sounds():
    synth = SoundSynth(SoundParams(tone_level=0.0))
    synth.render(1000)
    at = synth.set_state(out_of_lane=True)
    assert at == synth.samples_rendered == 1000
    x = np.concatenate([np.zeros(1000), synth.render(480), synth.render(480)])
    first = int(np.flatnonzero(np.abs(x) > 1e-9)[0])
    assert at <= first < at + 5                    # the 2 ms ramp starts at once
