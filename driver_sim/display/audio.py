# SPDX-License-Identifier: Apache-2.0
"""The subject's sound, synthesised in numpy: a speed tone and the lane buzzer.

Odhams (2006) 2.1.2-2.1.3: the target computer's D/A card put out "a voltage proportional
to speed, which is used to generate a sound with frequency proportional to speed" (an
audible tone "to imitate the speed dependent road and engine noises of a real vehicle"),
and a second signal that "switches on the path constraint buzzer"; 2.1.6: "buzzers sounded
whenever the vehicle left the left hand lane", i.e. when |e_y| > (W - W_v)/2 (the
``lane_departure`` flag of the ``lateral_error`` topic). The thesis gives neither the
tone's Hz per m/s nor the buzzer's sound: the defaults below are ours.

* Tone: a sine of frequency ``f = base_hz + hz_per_mps * |U|``. Its phase is accumulated
  sample by sample, and within each block the frequency ramps linearly from the previous
  block's end value to the new target, so neither the phase nor the frequency ever jumps
  (no clicks when the speed changes). Below 20 Hz the tone fades out (``base_hz = 0`` is
  strictly proportional, as in the thesis, and silent at a standstill rather than DC).
* Buzzer: a band-limited square wave (odd harmonics up to the Nyquist frequency: no
  aliasing; one period in a wavetable) at ``buzzer_hz``, gated on and off at
  ``buzzer_gate_hz`` (50 % duty), with 2 ms linear ramps at every gate edge. It starts,
  in its "on" half, at the first sample of the first block rendered after the departure
  (latency: at most one block, e.g. 10 ms), and fades out over 2 ms at the first block
  after the car is back in the lane.

Threads: `SoundSynth.set_state` (the display / ROS thread) and `SoundSynth.render` (the
audio callback) share the state under a lock; render does all the work.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = ['SoundParams', 'SoundSynth', 'tone_hz']

#: Below this frequency the tone fades out linearly (inaudible anyway) [Hz].
_FADE_BELOW_HZ = 20.0
#: Ramp of the buzzer gate's edges (attack and release) [s]: click-free, well under 20 ms.
_GATE_RAMP_S = 0.002
#: Samples of the buzzer's one-period wavetable.
_TABLE_SIZE = 4096
#: The highest speed the vehicle reaches (the speedometer's 0-65 m/s) [m/s].
_TOP_SPEED_MPS = 65.0


@dataclass(frozen=True, slots=True)
class SoundParams:
    """The speed tone and the lane buzzer (thesis 2.1.3, 2.1.6; values are ours).

    Attributes
    ----------
    sample_rate_hz : int
        Output sample rate [Hz].
    base_hz : float
        Tone frequency at a standstill [Hz]; 0: strictly proportional to speed.
    hz_per_mps : float
        Tone frequency per m/s of speed [Hz/(m/s)]: 60 Hz + 6 Hz per m/s gives 180 Hz
        at 20 m/s and 450 Hz at 65 m/s, well below the buzzer.
    tone_level : float
        Peak amplitude of the tone, full scale 1 [-]; 0: no tone.
    buzzer_hz : float
        Fundamental of the buzzer's square wave [Hz].
    buzzer_gate_hz : float
        On/off rate of the buzzer (50 % duty) [Hz].
    buzzer_level : float
        Peak amplitude of the buzzer's square wave, full scale 1 [-]; 0: no buzzer.
    """

    sample_rate_hz: int = param(48000, unit='Hz', doc='output sample rate',
                                range=(8000, 192000))
    base_hz: float = param(60.0, unit='Hz', doc='speed tone at a standstill (0: strictly '
                           'proportional to speed, thesis 2.1.3)', range=(0.0, 2000.0))
    hz_per_mps: float = param(6.0, unit='Hz/(m/s)', doc='speed tone: Hz per m/s of speed '
                              '(thesis 2.1.3: frequency proportional to speed)',
                              range=(0.0, 100.0))
    tone_level: float = param(0.3, unit='-', doc='speed tone peak amplitude (full scale 1)',
                              range=(0.0, 1.0))
    buzzer_hz: float = param(800.0, unit='Hz', doc='lane buzzer square-wave fundamental '
                             '(thesis 2.1.6)', range=(50.0, 5000.0))
    buzzer_gate_hz: float = param(5.0, unit='Hz', doc='lane buzzer on/off rate (50 % duty)',
                                  range=(0.5, 50.0))
    buzzer_level: float = param(0.3, unit='-', doc='lane buzzer peak amplitude (full '
                                'scale 1)', range=(0.0, 1.0))

    def __post_init__(self) -> None:
        nyquist = self.sample_rate_hz / 2.0
        for name, (lo, hi) in (('base_hz', (0.0, 2000.0)), ('hz_per_mps', (0.0, 100.0)),
                               ('tone_level', (0.0, 1.0)), ('buzzer_hz', (50.0, 5000.0)),
                               ('buzzer_gate_hz', (0.5, 50.0)),
                               ('buzzer_level', (0.0, 1.0))):
            value = getattr(self, name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ConfigError(f'sound: {name} must be in [{lo:g}, {hi:g}], got {value!r}')
        if not 8000 <= self.sample_rate_hz <= 192000:
            raise ConfigError(f'sound: sample_rate_hz must be in [8000, 192000], got '
                              f'{self.sample_rate_hz!r}')
        top = self.base_hz + self.hz_per_mps * _TOP_SPEED_MPS
        if top >= nyquist / 2.0:
            raise ConfigError(f'sound: the tone at {_TOP_SPEED_MPS:g} m/s would be {top:g} Hz, '
                              f'above a quarter of the sample rate ({nyquist / 2.0:g} Hz); '
                              'lower base_hz or hz_per_mps, or raise sample_rate_hz')
        if self.tone_level + self.buzzer_level > 1.0:
            raise ConfigError(f'sound: tone_level + buzzer_level must be <= 1 (no clipping), '
                              f'got {self.tone_level:g} + {self.buzzer_level:g}')
        if self.buzzer_gate_hz * _GATE_RAMP_S * 4.0 > 1.0:
            raise ConfigError(f'sound: buzzer_gate_hz {self.buzzer_gate_hz:g} leaves no room '
                              f'for the {_GATE_RAMP_S * 1e3:g} ms gate ramps; lower it')


def tone_hz(params: SoundParams, speed_mps: float) -> float:
    """The speed tone's frequency at `speed_mps` [Hz] (thesis 2.1.3).

    Parameters
    ----------
    params : SoundParams
        The sound.
    speed_mps : float
        Vehicle speed U [m/s]; its magnitude counts (NaN counts as 0).

    Returns
    -------
    float
        ``base_hz + hz_per_mps * |U|``, capped at the top speed's frequency.
    """
    u = abs(float(speed_mps)) if math.isfinite(speed_mps) else 0.0
    return params.base_hz + params.hz_per_mps * min(u, 2.0 * _TOP_SPEED_MPS)


class SoundSynth:
    """Phase-continuous speed tone plus lane buzzer, rendered block by block.

    Parameters
    ----------
    params : SoundParams
        The sound.

    Notes
    -----
    `set_state` may be called from any thread; `render` from one thread (the audio
    callback). The frequency of the first block starts at the first speed set.
    """

    def __init__(self, params: SoundParams | None = None) -> None:
        self.params = params or SoundParams()
        p = self.params
        self._lock = threading.Lock()
        self._target_hz = tone_hz(p, 0.0)
        self._out_of_lane = False
        self._started = False
        # render-thread state
        self._hz = self._target_hz          # tone frequency at the end of the last block
        self._phase = 0.0                   # tone phase [cycles], in [0, 1)
        self._buzz_phase = 0.0              # buzzer carrier phase [cycles]
        self._gate_phase = 0.0              # buzzer gate phase [cycles]
        self._buzzing = False
        n_harm = int((p.sample_rate_hz / 2.0 - 1.0) // p.buzzer_hz)
        self._harmonics = np.arange(1, n_harm + 1, 2, dtype=np.float64)   # odd only
        self._ramp_cycles = _GATE_RAMP_S * p.buzzer_gate_hz
        # one period of the band-limited square, looked up with linear interpolation
        # (the 29th harmonic spans 141 table steps: error < 1e-4); its Gibbs overshoot
        # (~18 %) scaled out so the peak is 1
        table = self._square(np.arange(_TABLE_SIZE) / _TABLE_SIZE)
        table /= np.max(np.abs(table))
        self._table = np.append(table, table[0])
        self._position = 0                  # first sample of the next block to render

    @property
    def samples_rendered(self) -> int:
        """Samples rendered so far (counting the block being rendered)."""
        return self._position

    def set_state(self, *, speed_mps: float | None = None,
                  out_of_lane: bool | None = None) -> int:
        """The vehicle's speed and whether it is out of the lane (any thread).

        Parameters
        ----------
        speed_mps : float, optional
            U [m/s] (``vehicle_state.speed_mps``); None: unchanged.
        out_of_lane : bool, optional
            ``lateral_error.lane_departure`` (|e_y| > (W - W_v)/2); None: unchanged.

        Returns
        -------
        int
            The stream position (sample index) from which the new state sounds: the first
            sample of the next block rendered.
        """
        with self._lock:
            if speed_mps is not None:
                self._target_hz = tone_hz(self.params, speed_mps)
                if not self._started:         # the first block starts at the first speed
                    self._hz = self._target_hz
                    self._started = True
            if out_of_lane is not None:
                self._out_of_lane = bool(out_of_lane)
            return self._position

    @property
    def buzzing(self) -> bool:
        """The buzzer was on in the last block rendered."""
        return self._buzzing

    def render(self, n: int) -> np.ndarray:
        """The next `n` samples, mono float64 in [-1, 1].

        Parameters
        ----------
        n : int
            Block length [samples], >= 1.

        Returns
        -------
        numpy.ndarray
            Shape (n,).
        """
        if n < 1:
            raise ConfigError(f'render: block length must be >= 1 sample, got {n!r}')
        p = self.params
        fs = float(p.sample_rate_hz)
        with self._lock:
            f1, out = self._target_hz, self._out_of_lane
            self._position += n
        f0 = self._hz
        i = np.arange(n, dtype=np.float64)
        # tone: f_j = f0 + (f1 - f0) (j + 1) / n reaches the target at the block's end;
        # phase_i = phase_0 + sum_{j < i} f_j / fs (the sample i is played at phase_i)
        cycles = (f0 * i + (f1 - f0) * i * (i + 1.0) / (2.0 * n)) / fs
        freq = f0 + (f1 - f0) * (i + 1.0) / n
        amp = p.tone_level * np.clip(freq / _FADE_BELOW_HZ, 0.0, 1.0)
        y = amp * np.sin(2.0 * np.pi * (self._phase + cycles))
        end_cycles = (f0 * n + (f1 - f0) * (n + 1.0) / 2.0) / fs
        self._phase = (self._phase + end_cycles) % 1.0
        self._hz = f1
        # buzzer (thesis 2.1.6): on from the first block after the departure
        if out and not self._buzzing:
            self._gate_phase = 0.0          # start in the on half, at the ramp's foot
            self._buzz_phase = 0.0
        if out or self._buzzing:
            y += self._buzzer(n, i, fs, release=not out)
        self._buzzing = out
        return y

    def _buzzer(self, n: int, i: np.ndarray, fs: float, *, release: bool) -> np.ndarray:
        p = self.params
        carrier_cycles = self._buzz_phase + p.buzzer_hz * i / fs
        pos = (carrier_cycles % 1.0) * _TABLE_SIZE
        k = pos.astype(np.intp)
        frac = pos - k
        square = self._table[k] * (1.0 - frac) + self._table[k + 1] * frac
        gate_cycles = self._gate_phase + p.buzzer_gate_hz * i / fs
        g = gate_cycles % 1.0
        r = self._ramp_cycles
        env = np.clip(np.minimum(g / r, (0.5 - g) / r), 0.0, 1.0)   # trapezoid, on half
        if release:                          # back in the lane: 2 ms fade from this block
            env *= np.clip(1.0 - i / (_GATE_RAMP_S * fs), 0.0, 1.0)
        self._buzz_phase = (self._buzz_phase + p.buzzer_hz * n / fs) % 1.0
        self._gate_phase = (self._gate_phase + p.buzzer_gate_hz * n / fs) % 1.0
        out: np.ndarray = p.buzzer_level * env * square
        return out

    def _square(self, cycles: np.ndarray) -> np.ndarray:
        """Band-limited square: 4/pi sum_k sin(2 pi k c) / k over odd k below Nyquist."""
        h = self._harmonics
        out: np.ndarray = (4.0 / np.pi) * (np.sin(2.0 * np.pi * np.outer(cycles, h)) / h).sum(1)
        return out
