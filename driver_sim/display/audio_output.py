# SPDX-License-Identifier: Apache-2.0
"""The synthesised sound to a sound card, through SDL's audio (pygame 2, `pygame._sdl2`).

`AudioOutput` opens an SDL output device (signed 16-bit stereo at the synth's rate, one
callback per ``block_s``) whose callback calls `SoundSynth.render` on SDL's audio thread.
Only SDL's audio subsystem is initialised (``pygame.init()`` would also open the mixer, a
second writer to the same device). ``audio: none`` opens nothing. When no device can be
opened (no sound card, no driver, a device name that does not exist) there is exactly one
warning, naming the cause and ``audio: none``, and the output stays silent: the session
goes on without sound.

Headless, SDL's disk driver writes what a sound card would play, in real time, to a raw
file: ``SDL_AUDIODRIVER=disk SDL_DISKAUDIOFILE=out.raw`` (s16 little-endian, stereo); the
tests read it back by FFT. SDL reads those variables when its audio starts: set them before
the first `AudioOutput.start` of the process.

`pygame._sdl2.audio.AudioDevice` is pygame's semi-private binding of SDL_OpenAudioDevice
(pinned pygame 2.6.1, SDL 2.28); pygame is imported only by `start`. Its ``pause`` and
``close`` call SDL holding the GIL while SDL's audio thread, holding the device lock, may
wait for the GIL to run the callback: a deadlock (3 of 20 runs hung here; 0 of 25 so). So
the device is paused and closed through ctypes on pygame's own SDL library (ctypes drops
the GIL during the call); pygame's ``close`` then only forgets the id.
"""

from __future__ import annotations

import ctypes
import os
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from driver_sim.core.param_meta import param
from driver_sim.display.audio import SoundSynth
from driver_sim.display.sdl import sdl_library
from driver_sim.errors import ConfigError, DriverSimWarning

__all__ = ['AUDIO_MODES', 'AudioOutput', 'AudioOutputParams']

AUDIO_MODES = ('on', 'none')
_CHANNELS = 2
_FULL_SCALE = 32767.0


@dataclass(frozen=True, slots=True)
class AudioOutputParams:
    """Where the sound goes.

    Attributes
    ----------
    audio : str
        ``on``: an SDL output device; ``none``: no sound at all.
    audio_block_s : float
        Length of one audio callback's block [s]: the output latency is about two blocks.
    audio_device : str
        SDL output device name; empty: the first the driver lists.
    """

    audio: str = param('on', unit='', doc='sound: on (SDL output device) or none',
                       choices=AUDIO_MODES)
    audio_block_s: float = param(0.01, unit='s', doc='audio callback block (latency ~2 blocks)',
                           range=(0.001, 0.1))
    audio_device: str = param('', unit='', doc='SDL output device name; empty: the first '
                              'listed')

    def __post_init__(self) -> None:
        if self.audio not in AUDIO_MODES:
            raise ConfigError(f'audio must be one of {", ".join(AUDIO_MODES)}, got '
                              f'{self.audio!r}')
        if not 0.001 <= self.audio_block_s <= 0.1:
            raise ConfigError(f'audio_block_s must be in [0.001, 0.1] s, got '
                              f'{self.audio_block_s!r}')


def _warn(text: str) -> None:
    warnings.warn(text, DriverSimWarning, stacklevel=3)


class AudioOutput:
    """An SDL output device playing a SoundSynth (see the module docstring).

    Parameters
    ----------
    synth : SoundSynth
        What to play; its ``sample_rate_hz`` is the device's rate.
    params : AudioOutputParams, optional
        Mode, block, device.
    on_warning : callable, optional
        Called with one line of text when there is no sound (default: a DriverSimWarning).

    Attributes
    ----------
    active : bool
        A device is open and playing.
    callbacks, callback_errors : int
        Audio callbacks run; those that failed (they play silence).
    device_name : str
        The open device ('' if none).
    """

    def __init__(self, synth: SoundSynth, params: AudioOutputParams | None = None, *,
                 on_warning: Callable[[str], None] | None = None) -> None:
        self.synth = synth
        self.params = params or AudioOutputParams()
        self._say = on_warning or _warn
        self._device: Any = None
        self._lock = threading.Lock()
        self.active = False
        self.callbacks = 0
        self.callback_errors = 0
        self.last_error = ''
        self.device_name = ''
        self.block_samples = max(1, int(round(self.params.audio_block_s
                                              * synth.params.sample_rate_hz)))

    def start(self) -> bool:
        """Open the device and start playing; False (one warning) if there is none.

        Returns
        -------
        bool
            Whether sound is playing (False for ``audio: none``, without a warning).
        """
        if self.params.audio == 'none' or self.active:
            return self.active
        try:
            self._device, self.device_name = self._open()
        except Exception as err:                    # no device: no sound
            self._say(f'no sound: {err}; the session goes on silent (set audio: none to '
                      'run without sound on purpose)')
            return False
        self._sdl_pause(self._device, 0)
        self.active = True
        return True

    @staticmethod
    def _sdl_pause(device: Any, pause_on: int) -> None:
        lib = sdl_library()
        if lib is None:
            device.pause(pause_on)
        else:
            lib.SDL_PauseAudioDevice(ctypes.c_uint32(device.deviceid), ctypes.c_int(pause_on))

    def _open(self) -> tuple[Any, str]:
        os.environ.setdefault('PYGAME_HIDE_SUPPORT_PROMPT', '1')
        try:
            import pygame._sdl2 as sdl2
            import pygame._sdl2.audio as sdl_audio
        except ImportError as err:
            raise ConfigError(f'pygame (SDL) is not installed ({err}); pip install '
                              'driver_sim[display]') from err
        driver = os.environ.get('SDL_AUDIODRIVER', '')
        try:
            sdl2.init_subsystem(sdl2.INIT_AUDIO)
        except Exception as err:                    # pygame's own error type
            raise ConfigError(f'SDL audio could not start (SDL_AUDIODRIVER={driver!r}): '
                              f'{err}') from err
        names = list(sdl_audio.get_audio_device_names(False))
        if not names:
            raise ConfigError(f'no audio output device (SDL_AUDIODRIVER={driver!r} lists '
                              'none)')
        name = self.params.audio_device or names[0]
        if name not in names:
            raise ConfigError(f'audio device {name!r} not found; devices: {", ".join(names)}')
        device = sdl_audio.AudioDevice(
            devicename=name, iscapture=False, frequency=self.synth.params.sample_rate_hz,
            audioformat=sdl_audio.AUDIO_S16, numchannels=_CHANNELS,
            chunksize=self.block_samples, allowed_changes=0, callback=self._callback)
        return device, name

    def _callback(self, _device: Any, mem: memoryview) -> None:   # SDL's audio thread
        n = len(mem) // (2 * _CHANNELS)
        try:
            y = self.synth.render(n)
            pcm = np.round(np.clip(y, -1.0, 1.0) * _FULL_SCALE).astype('<i2')
            mem[:] = np.repeat(pcm, _CHANNELS).tobytes()
            self.callbacks += 1
        except Exception as err:                    # play silence, count it
            mem[:] = bytes(len(mem))
            self.callback_errors += 1
            self.last_error = repr(err)

    def close(self) -> None:
        """Stop playing and close the device (idempotent)."""
        with self._lock:
            device, self._device = self._device, None
            self.active = False
        if device is not None:
            lib = sdl_library()
            if lib is not None:             # without the GIL: the callback may be waiting
                lib.SDL_PauseAudioDevice(ctypes.c_uint32(device.deviceid), ctypes.c_int(1))
                lib.SDL_CloseAudioDevice(ctypes.c_uint32(device.deviceid))
            else:
                device.pause(1)
            device.close()                  # a closed id: SDL ignores it; pygame forgets it

    def diagnostics(self) -> dict[str, Any]:
        """Counters for /diagnostics: active, device, callbacks, callback errors."""
        return {'audio_active': self.active, 'audio_device': self.device_name,
                'audio_callbacks': self.callbacks,
                'audio_callback_errors': self.callback_errors,
                'audio_last_error': self.last_error}
