# SPDX-License-Identifier: Apache-2.0
"""AudioOutput end to end through SDL: its disk driver's file read back by FFT; no device.

Each case runs in its own interpreter (audio_device_run.py): SDL's audio is per process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from sound_analysis import band_fraction, buzzer_present, peak_hz, windows

from driver_sim.display.audio import SoundParams, tone_hz
from driver_sim.display.audio_output import AudioOutputParams
from driver_sim.errors import ConfigError

pytest.importorskip('pygame')

RUN = Path(__file__).with_name('audio_device_run.py')
REPO = Path(__file__).resolve().parents[2]


def _run(env_extra: dict[str, str], *args: str) -> dict:
    env = {**os.environ, **env_extra, 'PYTHONPATH': str(REPO)}
    out = subprocess.run([sys.executable, str(RUN), *args], capture_output=True, text=True,
                         env=env, timeout=60, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_disk_driver_file_holds_the_speed_tone_and_the_buzzer_when_out_of_lane(tmp_path):
    raw = tmp_path / 'out.raw'
    r = _run({'SDL_AUDIODRIVER': 'disk', 'SDL_DISKAUDIOFILE': str(raw)})
    assert r['active'] and r['warnings'] == [], r
    assert r['diag']['audio_device'] and r['diag']['audio_callback_errors'] == 0
    pcm = np.frombuffer(raw.read_bytes(), '<i2').reshape(-1, 2)
    assert np.array_equal(pcm[:, 0], pcm[:, 1])                     # stereo, same both
    x = pcm[:, 0] / 32767.0
    fs = r['fs']
    # the stream's first sample is sin(0) = 0, its second is not: what came before it is
    # silence the device played before the first callback
    start = int(np.flatnonzero(x)[0]) - 1
    assert 0 <= start < 20 * r['block']
    m = {k: v + start for k, v in r['marks'].items()}
    assert len(x) >= m['end'] - 2 * r['block']          # the last blocks may be unwritten
    p = SoundParams()
    spans = {'in lane, 20 m/s': (start, m['out'], 20.0, False),
             'out of lane, 20 m/s': (m['out'], m['back'], 20.0, True),
             'in lane, 40 m/s': (m['back'], min(m['end'], len(x)), 40.0, False)}
    for what, (a, b, speed, out) in spans.items():
        # skip the first 20 ms of each span (onset, release, the speed's 10 ms ramp)
        seg = x[a + fs // 50:b]
        wins = list(windows(seg, fs, 0.1, 0.025))
        assert len(wins) >= 10, what
        peaks = [peak_hz(w, fs, below_hz=650.0) for _t, w in wins]
        assert np.allclose(peaks, tone_hz(p, speed), rtol=0.01), (what, peaks)
        share = np.mean([buzzer_present(w, fs) for _t, w in wins])
        if out:
            assert share >= 0.25, (what, share)
        else:
            assert share == 0.0, (what, share)
    # onset: the first 10 ms window holding the buzzer starts within 20 ms of the change
    onset = next(t for t, w in windows(x[m['out']:], fs, 0.01, 0.0025)
                 if band_fraction(w, fs) > 0.05)
    assert onset <= 0.020, onset


def test_without_a_device_one_warning_and_the_session_goes_on():
    r = _run({'SDL_AUDIODRIVER': 'no_such_driver'})
    assert r['active'] is False and r['marks'] == {}
    assert len(r['warnings']) == 1, r['warnings']
    assert 'no sound' in r['warnings'][0] and 'audio: none' in r['warnings'][0]
    assert 'no_such_driver' in r['warnings'][0]


def test_an_unknown_device_name_is_one_warning_listing_the_devices(tmp_path):
    r = _run({'SDL_AUDIODRIVER': 'disk', 'SDL_DISKAUDIOFILE': str(tmp_path / 'x.raw')},
             'on', 'Nonexistent card')
    assert r['active'] is False
    assert len(r['warnings']) == 1
    assert "'Nonexistent card' not found; devices: System audio output device" in \
        r['warnings'][0]


def test_audio_none_opens_nothing_and_says_nothing(tmp_path):
    raw = tmp_path / 'none.raw'
    r = _run({'SDL_AUDIODRIVER': 'disk', 'SDL_DISKAUDIOFILE': str(raw)}, 'none')
    assert r['active'] is False and r['warnings'] == []
    assert not raw.exists()


def test_bad_output_parameters_are_refused_by_name():
    with pytest.raises(ConfigError, match='audio must be one of on, none'):
        AudioOutputParams(audio='loud')
    with pytest.raises(ConfigError, match='audio_block_s'):
        AudioOutputParams(audio_block_s=0.5)
