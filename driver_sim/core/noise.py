# SPDX-License-Identifier: Apache-2.0
"""Driver noise eta = H(q) e: white, or coloured by the filter M of Odhams (2006) eq. 4.23."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import numpy.typing as npt

from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = [
    'NOISE_COLOURS',
    'NoiseGenerator',
    'NoiseParams',
    'driver_noise',
    'filter_h2_norm',
    'white_noise_scale',
    'noise_filter',
    'noise_filter_m_continuous',
]

FloatArray = npt.NDArray[np.float64]

NOISE_COLOURS = ('white', 'M')
_SCALINGS = ('sample', 'expected')


@dataclass(frozen=True, slots=True)
class NoiseParams:
    """Driver noise referred to the steering-wheel angle (section 4.1, Figure 4.1).

    Attributes
    ----------
    rms_rad : float
        Xi(eta), the RMS of the noise after the colouring filter [rad]; 0 disables noise.
        The thesis's base value is 10 deg (section 4.2.1.2).
    colour : str
        ``'M'`` (eq. 4.23) or ``'white'`` (H = 1).
    pole_freq_hz : float
        Cut-off of the 2nd-order Butterworth poles of M [Hz] (1 Hz).
    zero_freq_hz : float
        Cut-on of the inverted 2nd-order Butterworth zeros of M [Hz] (9 Hz).
    """

    rms_rad: float = param(0.0, unit='rad', doc='Xi(eta), RMS of the coloured noise; 0: none '
                           '(section 4.2.1.2: base 10 deg)', range=(0.0, 10.0))
    colour: str = param('M', unit='', doc='noise colour: M (eq. 4.23) or white',
                        choices=NOISE_COLOURS)
    pole_freq_hz: float = 1.0
    zero_freq_hz: float = 9.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rms_rad) and self.rms_rad >= 0.0):
            raise ConfigError(f'noise rms must be finite and >= 0, got {self.rms_rad!r}; '
                              'set noise_rms_deg in the driver parameter file')
        if self.colour not in NOISE_COLOURS:
            raise ConfigError(f'unknown noise colour {self.colour!r}; valid colours: '
                              f'{", ".join(NOISE_COLOURS)}')
        for name in ('pole_freq_hz', 'zero_freq_hz'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f'noise {name} must be > 0, got {v!r}')


def noise_filter_m_continuous(pole_freq_hz: float = 1.0, zero_freq_hz: float = 9.0,
                              ) -> tuple[FloatArray, FloatArray]:
    """M(s) of eq. 4.23 built from its description, highest power first.

    Poles of a 2nd-order Butterworth low-pass at `pole_freq_hz`, zeros of an inverted
    2nd-order Butterworth at `zero_freq_hz`, unit DC gain. At the defaults this is
    ``(39.48 s^2 + 3157 s + 126242) / (3198 s^2 + 28414 s + 126242)``, the printed
    eq. 4.23 to the digits given.

    Parameters
    ----------
    pole_freq_hz, zero_freq_hz : float
        Corner frequencies [Hz].

    Returns
    -------
    num, den : (3,) ndarray
        Polynomial coefficients of M(s).
    """
    wp, wz = 2.0 * np.pi * pole_freq_hz, 2.0 * np.pi * zero_freq_hz
    num = wp * wp * np.array([1.0, np.sqrt(2.0) * wz, wz * wz])
    den = wz * wz * np.array([1.0, np.sqrt(2.0) * wp, wp * wp])
    return num, den


def noise_filter(params: NoiseParams, sample_period_s: float,
                 ) -> tuple[FloatArray, FloatArray]:
    """Discrete colouring filter H(q) at `sample_period_s`.

    Parameters
    ----------
    params : NoiseParams
        Noise colour.
    sample_period_s : float
        T [s]; M is discretised with the Tustin transform (section 4.2.1.2).

    Returns
    -------
    b, a : ndarray
        ``lfilter`` coefficients; ``([1], [1])`` for white noise.
    """
    if not (np.isfinite(sample_period_s) and sample_period_s > 0.0):
        raise ConfigError(f'sample_period_s must be > 0, got {sample_period_s!r}')
    if params.colour == 'white':
        return np.array([1.0]), np.array([1.0])
    num, den = noise_filter_m_continuous(params.pole_freq_hz, params.zero_freq_hz)
    b, a = _signal().bilinear(num, den, fs=1.0 / sample_period_s)
    return np.asarray(b, dtype=float), np.asarray(a, dtype=float)


def filter_h2_norm(b: FloatArray, a: FloatArray) -> float:
    """RMS of the filter ``b / a`` output for unit-variance white input (its H2 norm).

    The white sequence is scaled by ``Xi(eta) / filter_h2_norm`` for an expected RMS.

    Parameters
    ----------
    b, a : ndarray
        ``lfilter`` coefficients (`noise_filter`).

    Returns
    -------
    float
        The H2 norm, from 20000 samples of the impulse response.
    """
    impulse = np.zeros(20000)
    impulse[0] = 1.0
    h = _signal().lfilter(b, a, impulse)
    return float(np.sqrt(np.sum(h * h)))


def driver_noise(n_samples: int, params: NoiseParams, sample_period_s: float,
                 rng: np.random.Generator, *, scale: str = 'sample') -> FloatArray:
    """Draw a noise sequence eta of `n_samples` samples.

    Parameters
    ----------
    n_samples : int
        Length of the sequence.
    params : NoiseParams
        Colour and RMS.
    sample_period_s : float
        T [s].
    rng : numpy.random.Generator
        Source of the white sequence e.
    scale : {'sample', 'expected'}
        ``'sample'`` scales the drawn sequence so its RMS is exactly `params.rms_rad`
        (what the thesis did, section 4.2); ``'expected'`` scales the white input by the
        filter's H2 norm, so the *expected* RMS is `params.rms_rad` and the sequence equals
        what `NoiseGenerator` produces sample by sample from the same `rng`.

    Returns
    -------
    eta : (n_samples,) ndarray
        Noise on the steering-wheel angle [rad].
    """
    if scale not in _SCALINGS:
        raise ConfigError(f'unknown noise scaling {scale!r}; valid: {", ".join(_SCALINGS)}')
    b, a = noise_filter(params, sample_period_s)
    e = rng.standard_normal(int(n_samples))
    if params.rms_rad == 0.0 or n_samples == 0:
        return np.zeros(int(n_samples))
    eta = _signal().lfilter(b, a, e)
    if scale == 'sample':
        rms = float(np.sqrt(np.mean(eta * eta)))
        return np.asarray(eta * (params.rms_rad / rms))
    return np.asarray(eta * white_noise_scale(params, b, a))


def white_noise_scale(params: NoiseParams, b: FloatArray, a: FloatArray) -> float:
    """g in ``eta = g H(q) e``: what unit-variance white e is scaled by for an *expected*
    RMS of Xi(eta) after the filter ``b / a`` (0 without noise).

    Parameters
    ----------
    params : NoiseParams
        Its ``rms_rad`` is Xi(eta).
    b, a : ndarray
        `noise_filter` of it.

    Returns
    -------
    float
        ``rms_rad / filter_h2_norm(b, a)``, or 0.
    """
    return 0.0 if params.rms_rad == 0.0 else params.rms_rad / filter_h2_norm(b, a)


class NoiseGenerator:
    """Streaming form of ``driver_noise(..., scale='expected')`` for online drivers.

    Parameters
    ----------
    params : NoiseParams
        Colour and RMS.
    sample_period_s : float
        T [s].
    rng : numpy.random.Generator
        Source of the white sequence; one normal draw per sample.
    """

    def __init__(self, params: NoiseParams, sample_period_s: float,
                 rng: np.random.Generator) -> None:
        self._b, self._a = noise_filter(params, sample_period_s)
        self._gain = white_noise_scale(params, self._b, self._a)
        self._rng = rng
        self._zi = np.zeros(max(len(self._a), len(self._b)) - 1)
        self._lfilter = _signal().lfilter

    def next(self) -> float:
        """Return the next noise sample [rad]."""
        e = self._rng.standard_normal()
        y, self._zi = self._lfilter(self._b, self._a, [e], zi=self._zi)
        return float(y[0]) * self._gain


def _signal() -> ModuleType:
    """``scipy.signal``, imported on first use: it takes ~1.2 s (it loads scipy.stats), and
    every node process imports this module through the parameter schema."""
    return importlib.import_module('scipy.signal')

