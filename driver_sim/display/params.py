# SPDX-License-Identifier: Apache-2.0
"""Parameters of the driver display (thesis section 2.1.2: one screen, 60 deg, ~50 Hz)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = ['DISPLAY_MODES', 'SPEED_UNITS', 'DisplayParams']

#: ``window``: on-screen OpenGL (pandagl); ``offscreen``: software renderer
#: (p3tinydisplay), no GPU or X server; ``none``: no picture (the node still runs).
DISPLAY_MODES = ('window', 'offscreen', 'none')
SPEED_UNITS = ('km/h', 'm/s')


@dataclass(frozen=True, slots=True)
class DisplayParams:
    """What the subject sees and how it is drawn.

    Attributes
    ----------
    display : str
        One of `DISPLAY_MODES`.
    width_px, height_px : int
        Window (or offscreen buffer) size [px].
    fullscreen : bool
        Full screen (window mode).
    three_screens : bool
        Three viewports side by side, 180 deg in all (the thesis's first set-up, 20 Hz).
    hfov_rad : float
        Horizontal field of view of one screen [rad] (60 deg, section 2.1.2).
    eye_height_m : float
        Driver's eye above the road [m].
    seat_offset_m : float
        Eye's lateral offset from the centre of mass, positive to the left [m]
        (-0.35: a right-hand-drive car, section 2.1.5's left-hand lane).
    eye_forward_m : float
        Eye ahead of the centre of mass [m].
    frame_rate_hz : float
        Frames per second the loop aims at [Hz].
    max_extrapolation_s : float
        The camera is extrapolated from the newest state to the frame's presentation
        time, by at most this [s] (a stalled stream then freezes the picture).
    view_range_m : float
        Road drawn ahead of the eye [m]; chunks beyond are not drawn.
    chunk_length_m : float
        Length of one scene chunk along the spine [m].
    speed_unit : str
        Speedometer unit, one of `SPEED_UNITS`.
    speedometer_max_mps : float
        Top of the dial [m/s] (65: every speed the vehicle reaches).
    tree_spacing_m : float
        Mean distance between trees along each side [m] (visual flow, section 2.1.3).
    countdown_s : float
        "Next trial" countdown [s], when the trial event does not schedule its start.
    """

    display: str = param('offscreen', unit='', doc='window | offscreen | none',
                         choices=DISPLAY_MODES)
    width_px: int = param(1280, unit='px', doc='window width', range=(160, 7680))
    height_px: int = param(720, unit='px', doc='window height', range=(90, 4320))
    fullscreen: bool = param(False, unit='', doc='full screen (window mode)')
    three_screens: bool = param(False, unit='', doc='three viewports, 180 deg (2.1.2)')
    hfov_rad: float = param(math.pi / 3.0, unit='rad',
                            doc='horizontal field of view per screen (60 deg, 2.1.2)',
                            range=(0.1, 2.5))
    eye_height_m: float = param(1.2, unit='m', doc='eye above the road', range=(0.3, 5.0))
    seat_offset_m: float = param(-0.35, unit='m', doc='eye left of the centre of mass',
                                 range=(-2.0, 2.0))
    eye_forward_m: float = param(0.0, unit='m', doc='eye ahead of the centre of mass',
                                 range=(-5.0, 5.0))
    frame_rate_hz: float = param(60.0, unit='Hz', doc='frames per second aimed at',
                                 range=(1.0, 240.0))
    max_extrapolation_s: float = param(0.1, unit='s',
                                       doc='longest camera extrapolation past a state',
                                       range=(0.0, 1.0))
    view_range_m: float = param(800.0, unit='m', doc='road drawn ahead', range=(50.0, 5000.0))
    chunk_length_m: float = param(50.0, unit='m', doc='scene chunk length',
                                  range=(5.0, 1000.0))
    speed_unit: str = param('km/h', unit='', doc='speedometer unit', choices=SPEED_UNITS)
    speedometer_max_mps: float = param(65.0, unit='m/s', doc='top of the dial',
                                       range=(10.0, 100.0))
    tree_spacing_m: float = param(25.0, unit='m', doc='mean tree spacing per side',
                                  range=(2.0, 1000.0))
    countdown_s: float = param(3.0, unit='s', doc='"next trial" countdown',
                               range=(0.0, 60.0))

    def __post_init__(self) -> None:
        if self.display not in DISPLAY_MODES:
            raise ConfigError(f'display must be one of {", ".join(DISPLAY_MODES)}, got '
                              f'{self.display!r}')
        if self.speed_unit not in SPEED_UNITS:
            raise ConfigError(f'speed_unit must be one of {", ".join(SPEED_UNITS)}, got '
                              f'{self.speed_unit!r}')
        for name in ('width_px', 'height_px'):
            if getattr(self, name) < 16:
                raise ConfigError(f'{name} must be >= 16, got {getattr(self, name)!r}')
        for name in ('hfov_rad', 'frame_rate_hz', 'view_range_m', 'chunk_length_m',
                     'speedometer_max_mps', 'tree_spacing_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f'{name} must be finite and > 0, got {value!r}')
        if not self.hfov_rad < math.pi:
            raise ConfigError(f'hfov_rad must be < pi (one screen), got {self.hfov_rad!r}')
        if not self.max_extrapolation_s >= 0.0:
            raise ConfigError('max_extrapolation_s must be >= 0, got '
                              f'{self.max_extrapolation_s!r}')

    @property
    def total_hfov_rad(self) -> float:
        """Field of view of all screens together [rad]."""
        return self.hfov_rad * (3 if self.three_screens else 1)
