# SPDX-License-Identifier: Apache-2.0
"""pygame's own SDL library, through ctypes, for what pygame does not bind (well).

pygame's wheels bundle libSDL2; `sdl_library` opens that same, already loaded, library
(so device ids and joystick handles are shared with pygame). Used for: pausing and closing
an audio device without holding the GIL (`audio_output`), updating joysticks without a
video subsystem and SDL's virtual joysticks (`joystick`, its tests).
"""

from __future__ import annotations

import ctypes
import glob
import os

__all__ = ['sdl_library']

_LIB: list[ctypes.CDLL | None] = []


def sdl_library() -> ctypes.CDLL | None:
    """pygame's libSDL2 (imports pygame); None if it cannot be found.

    Returns
    -------
    ctypes.CDLL or None
        The library, with the restypes of the functions driver_sim calls set.
    """
    if _LIB:
        return _LIB[0]
    os.environ.setdefault('PYGAME_HIDE_SUPPORT_PROMPT', '1')
    import pygame
    paths: list[str] = []
    try:
        with open('/proc/self/maps') as maps:              # Linux: the one loaded
            paths = sorted({line.split()[-1] for line in maps if 'libSDL2-2' in line})
    except OSError:
        pass
    if not paths:
        here = os.path.dirname(pygame.__file__)
        paths = sorted(glob.glob(os.path.join(here, os.pardir, 'pygame.libs', 'libSDL2*'))
                       + glob.glob(os.path.join(here, '*SDL2*')))
    lib = None
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
            for name in ('SDL_PauseAudioDevice', 'SDL_CloseAudioDevice', 'SDL_JoystickUpdate'):
                getattr(lib, name).restype = None
            lib.SDL_JoystickFromInstanceID.restype = ctypes.c_void_p
            lib.SDL_JoystickGetAttached.argtypes = [ctypes.c_void_p]
            lib.SDL_JoystickGetAttached.restype = ctypes.c_int
            break
        except (OSError, AttributeError):
            lib = None
    _LIB.append(lib)
    return lib
