# SPDX-License-Identifier: Apache-2.0
"""A USB game wheel or joystick (e.g. a Logitech G29) through SDL (pygame.joystick).

Issue 11, point 3: a person with a game wheel but no CAN rig. The axis mapping is a YAML
file (``params/joystick_g29.yaml`` is shipped; read by ``io.mapping_file``, checked by
`parse_joystick_mapping`)::

    device: G29            # a part of the SDL joystick name (any case); '' : the first
    steer:    {axis: 0, raw_at_zero: 0.0, raw_at_full: 1.0, full_value: -7.853981633974483}
    throttle: {axis: 2, raw_at_zero: 1.0, raw_at_full: -1.0, full_value: 1.0}
    brake:    {axis: 3, raw_at_zero: 1.0, raw_at_full: -1.0, full_value: 1.0}

Each role maps SDL's axis value r in [-1, 1] linearly: ``raw_at_zero`` gives 0 and
``raw_at_full`` gives ``full_value`` (steer: the wheel angle delta [rad], positive left;
pedals: the ratio 1). Values within ``deadzone`` of ``raw_at_zero`` give 0. The steering
angle is limited to +-|full_value|, pedal ratios to [0, 1]. ``throttle`` and ``brake`` are
optional (a joystick without pedals: 0). Unknown keys are refused, naming the valid ones.

SDL's joystick state is updated here (``SDL_JoystickUpdate`` through ctypes on pygame's
SDL, `display.sdl`) so no video subsystem or event loop is needed; the sampling thread
(`desk_input.InputSampler`) reads it at ``rate_hz``. No matching joystick at `start`: one
warning listing those SDL sees, and stale samples; unplugged later: stale samples.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from driver_sim.core.param_meta import param
from driver_sim.display.desk_input import InputSample, InputSampler
from driver_sim.display.sdl import sdl_library
from driver_sim.errors import ConfigError

__all__ = ['AxisMap', 'JoystickInput', 'JoystickMapping', 'JoystickParams',
           'default_mapping_path', 'map_axes', 'parse_joystick_mapping']

_ROLES = ('steer', 'throttle', 'brake')
_TOP_KEYS = ('device', *_ROLES)


@dataclass(frozen=True, slots=True)
class AxisMap:
    """One role's SDL axis and its linear map.

    Attributes
    ----------
    axis : int
        SDL axis index.
    raw_at_zero, raw_at_full : float
        Axis values (in [-1, 1]) giving 0 and `full_value`.
    full_value : float
        The role's value at `raw_at_full` (rad for the steer, 1 for a pedal).
    deadzone : float
        Axis values within this of `raw_at_zero` give 0.
    """

    axis: int = param(unit='-', doc='SDL axis index', range=(0, 63))
    raw_at_zero: float = param(unit='-', doc='axis value giving 0', range=(-1.0, 1.0))
    raw_at_full: float = param(unit='-', doc='axis value giving full_value',
                               range=(-1.0, 1.0))
    full_value: float = param(unit='rad or -', doc='value at raw_at_full (steer: rad, '
                              'positive left; pedals: 1)', range=(-100.0, 100.0))
    deadzone: float = param(0.0, unit='-', doc='axis values this close to raw_at_zero give 0',
                            range=(0.0, 1.0))

    def value(self, raw: float) -> float:
        """The mapped value of axis value `raw` (not limited)."""
        d = raw - self.raw_at_zero
        if abs(d) <= self.deadzone:
            return 0.0
        return d / (self.raw_at_full - self.raw_at_zero) * self.full_value


@dataclass(frozen=True, slots=True)
class JoystickMapping:
    """A mapping file: which device, which axis plays which role.

    Attributes
    ----------
    device : str
        Part of the SDL joystick name (case-insensitive); '': the first joystick.
    steer : AxisMap
        The wheel angle.
    throttle, brake : AxisMap or None
        Pedal ratios (None: 0).
    source : str
        Where it was read from (for messages).
    """

    device: str
    steer: AxisMap
    throttle: AxisMap | None = None
    brake: AxisMap | None = None
    source: str = ''


@dataclass(frozen=True, slots=True)
class JoystickParams:
    """The game-wheel input.

    Attributes
    ----------
    mapping_file : str
        The axis mapping YAML; empty: the shipped ``params/joystick_g29.yaml``.
    rate_hz : float
        Sample (publish) rate of steer_cmd and pedals [Hz], >= 100.
    """

    mapping_file: str = param('', unit='', doc='joystick axis mapping YAML; empty: '
                              'params/joystick_g29.yaml')
    rate_hz: float = param(200.0, unit='Hz', doc='steer_cmd and pedals rate (joystick)',
                           range=(100.0, 1000.0))

    def __post_init__(self) -> None:
        if not 100.0 <= self.rate_hz <= 1000.0:
            raise ConfigError(f'joystick: rate_hz must be in [100, 1000] Hz, got '
                              f'{self.rate_hz!r}')


def default_mapping_path() -> Path:
    """The shipped ``params/joystick_g29.yaml``: installed share/ first, then the source tree."""
    import sys
    rel = Path('share') / 'driver_sim' / 'params' / 'joystick_g29.yaml'
    for prefix in (sys.prefix, *os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)):
        if prefix and (Path(prefix) / rel).is_file():
            return Path(prefix) / rel
    return Path(__file__).resolve().parents[2] / 'params' / 'joystick_g29.yaml'


def _axis_map(raw: Any, where: str) -> AxisMap:
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{where} must be a mapping of axis, raw_at_zero, raw_at_full, '
                          f'full_value[, deadzone], got {raw!r}')
    keys = ('axis', 'raw_at_zero', 'raw_at_full', 'full_value', 'deadzone')
    bad = sorted(set(raw) - set(keys))
    if bad:
        raise ConfigError(f'{where}: unknown key(s) {", ".join(map(str, bad))}; valid: '
                          f'{", ".join(keys)}')
    missing = [k for k in keys[:4] if k not in raw]
    if missing:
        raise ConfigError(f'{where}: missing key(s) {", ".join(missing)}')
    axis = raw['axis']
    if isinstance(axis, bool) or not isinstance(axis, int) or not 0 <= axis <= 63:
        raise ConfigError(f'{where}.axis must be an integer in [0, 63], got {axis!r}')
    values = {}
    for k, (lo, hi) in (('raw_at_zero', (-1.0, 1.0)), ('raw_at_full', (-1.0, 1.0)),
                        ('full_value', (-100.0, 100.0)), ('deadzone', (0.0, 1.0))):
        v = raw.get(k, 0.0)
        if isinstance(v, bool) or not isinstance(v, float):
            hint = f'; write {v}.0' if isinstance(v, int) and not isinstance(v, bool) else ''
            raise ConfigError(f'{where}.{k} must be a float, got {v!r}{hint}')
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ConfigError(f'{where}.{k} must be in [{lo:g}, {hi:g}], got {v!r}')
        values[k] = v
    if values['raw_at_zero'] == values['raw_at_full']:
        raise ConfigError(f'{where}: raw_at_zero and raw_at_full must differ, both '
                          f'{values["raw_at_zero"]!r}')
    if values['full_value'] == 0.0:
        raise ConfigError(f'{where}.full_value must not be 0')
    return AxisMap(axis=axis, **values)


def parse_joystick_mapping(doc: Mapping[str, Any], source: str) -> JoystickMapping:
    """Check a joystick mapping (a mapping file's content, see the module docstring).

    Parameters
    ----------
    doc : Mapping
        The file's top-level mapping (``io.mapping_file.read_mapping`` reads it).
    source : str
        Where it came from (the file), for messages.

    Returns
    -------
    JoystickMapping

    Raises
    ------
    ConfigError
        For an unknown key (the valid ones are named), a missing ``steer``, a value of the
        wrong type or out of range, or two roles on one axis.
    """
    p = source
    if not isinstance(doc, Mapping):
        raise ConfigError(f'joystick mapping {p}: must be a mapping with keys '
                          f'{", ".join(_TOP_KEYS)}')
    bad = sorted(set(doc) - set(_TOP_KEYS), key=str)
    if bad:
        raise ConfigError(f'{p}: unknown key(s) {", ".join(map(str, bad))}; valid: '
                          f'{", ".join(_TOP_KEYS)}')
    if 'steer' not in doc:
        raise ConfigError(f'{p}: missing key steer (the wheel axis)')
    device = doc.get('device', '')
    if device is None:
        device = ''
    if not isinstance(device, str):
        raise ConfigError(f'{p}: device must be a string (part of the joystick name), got '
                          f'{device!r}')
    maps = {r: _axis_map(doc[r], f'{p}: {r}') for r in _ROLES if doc.get(r) is not None}
    axes = [m.axis for m in maps.values()]
    if len(set(axes)) != len(axes):
        raise ConfigError(f'{p}: two roles on one axis: '
                          f'{", ".join(f"{r}={m.axis}" for r, m in maps.items())}')
    return JoystickMapping(device, maps['steer'], maps.get('throttle'), maps.get('brake'),
                           source)


def map_axes(mapping: JoystickMapping, axes: Sequence[float]) -> tuple[float, float, float]:
    """Wheel angle [rad] and throttle and brake ratios of SDL axis values `axes`.

    Parameters
    ----------
    mapping : JoystickMapping
        The roles.
    axes : sequence of float
        Every axis value of the joystick, index = SDL axis; a role whose axis is missing
        reads ``raw_at_zero`` (0).

    Returns
    -------
    (float, float, float)
        steer_rad within +-|steer.full_value|, throttle and brake ratios within [0, 1].
    """
    def read(m: AxisMap | None) -> float:
        if m is None or m.axis >= len(axes):
            return 0.0
        return m.value(float(axes[m.axis]))

    lim = abs(mapping.steer.full_value)
    steer = min(max(read(mapping.steer), -lim), lim)
    throttle = min(max(read(mapping.throttle), 0.0), 1.0)
    brake = min(max(read(mapping.brake), 0.0), 1.0)
    return steer, throttle, brake


def _warn(text: str) -> None:
    import warnings

    from driver_sim.errors import DriverSimWarning
    warnings.warn(text, DriverSimWarning, stacklevel=3)


class JoystickInput:
    """A joystick sampled at `rate_hz`, each sample handed to `publish`.

    Parameters
    ----------
    mapping : JoystickMapping
        Device and axes (`parse_joystick_mapping`).
    rate_hz : float
        Sample rate [Hz].
    publish : callable
        Called with each InputSample (on the sampling thread).
    on_warning : callable, optional
        Called with one line when no joystick matches (default: a DriverSimWarning).
    clock : callable, optional
        Monotonic time [s] (default ``time.monotonic``).
    """

    def __init__(self, mapping: JoystickMapping, rate_hz: float,
                 publish: Callable[[InputSample], None], *,
                 on_warning: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.mapping = mapping
        self._say = on_warning or _warn
        self._clock = clock
        self._joystick: Any = None
        self._ptr: int | None = None
        self._lib: Any = None
        self._prev: tuple[float, float] | None = None
        self.device_name = ''
        self.sampler = InputSampler(self.sample, publish, rate_hz, clock=clock,
                                    name='joystick-input')

    def open(self) -> bool:
        """Find and open the joystick; False (one warning) if none matches."""
        os.environ.setdefault('PYGAME_HIDE_SUPPORT_PROMPT', '1')
        import pygame
        pygame.joystick.init()
        self._lib = sdl_library()
        if self._lib is not None:
            self._lib.SDL_JoystickUpdate()
        names = [pygame.joystick.Joystick(i).get_name()
                 for i in range(pygame.joystick.get_count())]
        want = self.mapping.device.lower()
        match = next((i for i, n in enumerate(names) if want in n.lower()), None)
        if match is None:
            self._say(f'no joystick matching {self.mapping.device!r} (from '
                      f'{self.mapping.source}); SDL sees: {", ".join(names) or "none"}; '
                      'steer_cmd and pedals are published stale')
            return False
        self._joystick = pygame.joystick.Joystick(match)
        self._joystick.init()
        self.device_name = names[match]
        if self._lib is not None:
            ptr = self._lib.SDL_JoystickFromInstanceID(self._joystick.get_instance_id())
            self._ptr = int(ptr) if ptr else None
        return True

    def start(self) -> bool:
        """Open the joystick and start sampling (stale samples if there is none)."""
        found = self.open()
        self.sampler.start()
        return found

    def close(self) -> None:
        """Stop sampling (idempotent)."""
        self.sampler.stop()

    def _attached(self) -> bool:
        if self._joystick is None:
            return False
        if self._lib is not None and self._ptr is not None:
            return bool(self._lib.SDL_JoystickGetAttached(self._ptr))
        return True

    def sample(self, t_s: float) -> InputSample:
        """Read the joystick now: the sample at `t_s` (stale if it is gone)."""
        if self._lib is not None:
            self._lib.SDL_JoystickUpdate()
        if not self._attached():
            angle = self._prev[1] if self._prev is not None else 0.0
            return InputSample(t_s, angle, 0.0, 0.0, 0.0, True)
        j = self._joystick
        axes = [j.get_axis(i) for i in range(j.get_numaxes())]
        steer, throttle, brake = map_axes(self.mapping, axes)
        prev, rate = self._prev, 0.0
        if prev is not None and t_s > prev[0]:
            rate = (steer - prev[1]) / (t_s - prev[0])
        self._prev = (t_s, steer)
        return InputSample(t_s, steer, rate, throttle, brake, False)

    def diagnostics(self) -> dict[str, object]:
        """Counters for /diagnostics."""
        return {'input': 'joystick', 'joystick': self.device_name or 'none',
                'input_samples': self.sampler.samples, 'input_overruns': self.sampler.overruns,
                'input_errors': self.sampler.errors, 'input_last_error': self.sampler.last_error}


def main() -> None:
    """``python -m driver_sim.display.joystick``: list the joysticks SDL sees, with axes."""
    os.environ.setdefault('PYGAME_HIDE_SUPPORT_PROMPT', '1')
    import pygame
    pygame.joystick.init()
    lib = sdl_library()
    if lib is not None:
        lib.SDL_JoystickUpdate()
    if not pygame.joystick.get_count():
        print('SDL sees no joystick')
    for i in range(pygame.joystick.get_count()):
        j = pygame.joystick.Joystick(i)
        j.init()
        axes = ', '.join(f'{k}: {j.get_axis(k):+.3f}' for k in range(j.get_numaxes()))
        print(f'{i}: {j.get_name()!r}, {j.get_numaxes()} axes ({axes}), '
              f'{j.get_numbuttons()} buttons')


if __name__ == '__main__':
    main()
