# SPDX-License-Identifier: Apache-2.0
"""Run a SoundSynth through AudioOutput for a scripted drive; print one JSON line.

Run in its own interpreter (SDL's audio state is global and reads SDL_AUDIODRIVER at its
start): ``python audio_device_run.py [audio] [device]``. The drive: 20 m/s in the lane,
out of the lane, back in the lane at 40 m/s; each change is marked at the stream position
where it takes effect (what set_state returns), waiting on the stream, not on a clock.
"""

from __future__ import annotations

import json
import sys
import time
import warnings

from driver_sim.display.audio import SoundSynth
from driver_sim.display.audio_output import AudioOutput, AudioOutputParams


def wait_rendered(synth: SoundSynth, n: int, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while synth.samples_rendered < n:
        if time.monotonic() > deadline:
            raise SystemExit(f'stream stuck at {synth.samples_rendered} of {n} samples')
        time.sleep(0.002)


def main() -> None:
    audio = sys.argv[1] if len(sys.argv) > 1 else 'on'
    device = sys.argv[2] if len(sys.argv) > 2 else ''
    synth = SoundSynth()
    fs = synth.params.sample_rate_hz
    synth.set_state(speed_mps=20.0, out_of_lane=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        out = AudioOutput(synth, AudioOutputParams(audio=audio, audio_device=device))
        active = out.start()
        marks = {}
        if active:
            wait_rendered(synth, int(0.6 * fs))
            marks['out'] = synth.set_state(out_of_lane=True)
            wait_rendered(synth, marks['out'] + int(0.6 * fs))
            marks['back'] = synth.set_state(speed_mps=40.0, out_of_lane=False)
            wait_rendered(synth, marks['back'] + int(0.5 * fs))
            marks['end'] = synth.samples_rendered
        diag = out.diagnostics()
        out.close()
        out.close()
    print(json.dumps({'active': active, 'marks': marks, 'fs': fs, 'diag': diag,
                      'block': out.block_samples,
                      'warnings': [str(w.message) for w in caught]}))


if __name__ == '__main__':
    main()
