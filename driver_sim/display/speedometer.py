# SPDX-License-Identifier: Apache-2.0
"""A large speedometer (section 2.1.3, "quantitative speed information"): dial geometry.

2-D, in dial units (radius 1, centre at the origin, x right, y up). The needle sweeps
clockwise over 270 deg from the lower left (0) to the lower right (the dial's top value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from driver_sim.display.mesh import Mesh, concat, strip
from driver_sim.errors import ConfigError

__all__ = ['NEEDLE_COLOR', 'Dial', 'dial_mesh', 'hub_mesh', 'needle_mesh', 'readout']

NEEDLE_COLOR = (0.95, 0.12, 0.08, 1.0)
_FACE = (0.08, 0.08, 0.10, 0.85)
_MARK = (0.92, 0.92, 0.92, 1.0)
_HUB = (0.30, 0.30, 0.32, 1.0)
_TO_UNIT = {'km/h': 3.6, 'm/s': 1.0}
_MAJOR = {'km/h': 20.0, 'm/s': 10.0}


@dataclass(frozen=True, slots=True)
class Dial:
    """Speedometer scale.

    Attributes
    ----------
    unit : str
        ``km/h`` or ``m/s``.
    max_mps : float
        Highest speed to show [m/s]; the dial's top is it in `unit`, rounded up to a
        major mark.
    start_rad, sweep_rad : float
        Needle angle at 0 (anticlockwise from +x) and the clockwise sweep to the top.
    """

    unit: str = 'km/h'
    max_mps: float = 65.0
    start_rad: float = 1.25 * math.pi
    sweep_rad: float = 1.5 * math.pi

    def __post_init__(self) -> None:
        if self.unit not in _TO_UNIT:
            raise ConfigError(f'speedometer unit must be one of {", ".join(_TO_UNIT)}, got '
                              f'{self.unit!r}')
        if not self.max_mps > 0.0:
            raise ConfigError(f'speedometer max_mps must be > 0, got {self.max_mps!r}')

    @property
    def major(self) -> float:
        """Major mark spacing, in `unit`."""
        return _MAJOR[self.unit]

    @property
    def top(self) -> float:
        """The dial's highest value, in `unit`."""
        return math.ceil(self.max_mps * _TO_UNIT[self.unit] / self.major - 1e-9) * self.major

    def to_unit(self, speed_mps: float) -> float:
        """Speed in the dial's unit."""
        return speed_mps * _TO_UNIT[self.unit]

    def needle_angle_rad(self, speed_mps: float) -> float:
        """Needle angle (anticlockwise from +x) for `speed_mps`, clamped to the dial."""
        frac = min(max(self.to_unit(speed_mps) / self.top, 0.0), 1.0)
        return self.start_rad - self.sweep_rad * frac

    def speed_from_angle_mps(self, angle_rad: float) -> float:
        """Inverse of `needle_angle_rad` (angles taken modulo 2 pi near the sweep)."""
        a = (self.start_rad - angle_rad) % (2.0 * math.pi)
        if a > self.sweep_rad + 0.5 * (2.0 * math.pi - self.sweep_rad):
            a -= 2.0 * math.pi
        return a / self.sweep_rad * self.top / _TO_UNIT[self.unit]

    def marks(self) -> list[tuple[float, float]]:
        """(value in unit, angle) of every major mark."""
        n = int(round(self.top / self.major))
        return [(k * self.major, self.start_rad - self.sweep_rad * k / n) for k in range(n + 1)]


def _disc(r: float, color: tuple[float, ...], n: int = 48) -> Mesh:
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    rim = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], 1)
    return strip(rim, np.zeros_like(rim), color)


def _mark(angle: float, r0: float, r1: float, half_width: float) -> Mesh:
    c, s = math.cos(angle), math.sin(angle)
    nx, ny = -s * half_width, c * half_width
    a = [[r0 * c + nx, r0 * s + ny, 0.0], [r1 * c + nx, r1 * s + ny, 0.0]]
    b = [[r0 * c - nx, r0 * s - ny, 0.0], [r1 * c - nx, r1 * s - ny, 0.0]]
    return strip(a, b, _MARK)


def dial_mesh(dial: Dial) -> Mesh:
    """Face, major and minor marks (as triangles: the software renderer draws no wide lines).

    Returns
    -------
    Mesh
        In dial units, z = 0.
    """
    parts = [_disc(1.0, _FACE)]
    n = int(round(2.0 * dial.top / dial.major))          # a minor mark between majors
    for k in range(n + 1):
        a = dial.start_rad - dial.sweep_rad * k / n
        major = k % 2 == 0
        parts.append(_mark(a, 0.78 if major else 0.86, 0.95, 0.025 if major else 0.012))
    return concat(parts)


def needle_mesh() -> Mesh:
    """The needle pointing along +x (rotate by `Dial.needle_angle_rad`), and the hub.

    The needle has no tail, so its pixels' centroid lies on its axis: tests read the
    speed back from the picture.
    """
    needle = Mesh(np.array([[0.0, 0.07, 0.0], [0.0, -0.07, 0.0], [0.88, 0.0, 0.0]],
                           np.float32),
                  np.tile(np.asarray(NEEDLE_COLOR, np.float32), (3, 1)),
                  np.array([[0, 1, 2]], np.int32))
    return needle


def hub_mesh() -> Mesh:
    """The hub over the needle's root."""
    return _disc(0.12, _HUB, 24)


def readout(speed_mps: float, dial: Dial) -> str:
    """The digital readout, e.g. ``'108 km/h'`` (whole units)."""
    return f'{dial.to_unit(max(speed_mps, 0.0)):.0f} {dial.unit}'
