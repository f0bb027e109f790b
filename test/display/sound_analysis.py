# SPDX-License-Identifier: Apache-2.0
"""An independent reader of a sound stream: Hann-windowed FFTs (shared display notes).

The speed tone's frequency is the spectral peak of a 100 ms Hann window, refined by
parabolic interpolation of the log magnitude (bins are 10 Hz wide at 100 ms: alone they
are ambiguous at 1 %). The buzzer is present in a window when its band holds more than
5 % of the window's spectral magnitude.
"""

from __future__ import annotations

import numpy as np

__all__ = ['band_fraction', 'buzzer_present', 'peak_hz', 'windows']

#: The buzzer band around its fundamental [Hz] and its share of the magnitude for presence.
BUZZER_BAND_HZ = (700.0, 900.0)
PRESENT_FRACTION = 0.05


def windows(x: np.ndarray, fs: float, length_s: float, hop_s: float):
    """(centre time [s], Hann-windowed segment) of every whole window of `x`."""
    n, hop = int(round(length_s * fs)), int(round(hop_s * fs))
    w = np.hanning(n)
    for start in range(0, len(x) - n + 1, hop):
        yield (start + n / 2.0) / fs, x[start:start + n] * w


def peak_hz(segment: np.ndarray, fs: float, *, below_hz: float = np.inf) -> float:
    """Frequency of the largest spectral peak below `below_hz` (parabolic interpolation)."""
    mag = np.abs(np.fft.rfft(segment))
    freqs = np.fft.rfftfreq(len(segment), 1.0 / fs)
    usable = np.flatnonzero((freqs > 0.0) & (freqs < below_hz))
    k = int(usable[np.argmax(mag[usable])])
    a, b, c = np.log(mag[k - 1:k + 2] + 1e-300)
    delta = 0.5 * (a - c) / (a - 2.0 * b + c)
    return float((k + delta) * fs / len(segment))


def band_fraction(segment: np.ndarray, fs: float, band_hz=BUZZER_BAND_HZ) -> float:
    """Share of the spectral magnitude of `segment` inside `band_hz`."""
    mag = np.abs(np.fft.rfft(segment))
    freqs = np.fft.rfftfreq(len(segment), 1.0 / fs)
    total = mag.sum()
    if total <= 0.0:
        return 0.0
    return float(mag[(freqs >= band_hz[0]) & (freqs <= band_hz[1])].sum() / total)


def buzzer_present(segment: np.ndarray, fs: float) -> bool:
    """The buzzer band holds more than 5 % of the magnitude of `segment`."""
    return band_fraction(segment, fs) > PRESENT_FRACTION
