# SPDX-License-Identifier: Apache-2.0
"""Build a road from a flat specification (YAML experiment, road_server parameters, CLI)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from driver_sim.core.param_meta import param
from driver_sim.core.road import Road
from driver_sim.core.road_generators import (
    ROAD_GENERATORS,
    RandomRoadParams,
    chapter2_experiment,
    curve_180,
    random_road,
    straight_road,
)
from driver_sim.errors import ConfigError
from driver_sim.io.road_file import read_road

__all__ = ['RoadSpec', 'build_road']


@dataclass(frozen=True, slots=True)
class RoadSpec:
    """What road to make. Field names are the road_server parameters and YAML keys.

    Attributes
    ----------
    kind : str
        ``random`` (eq. 4.24), ``curve_180``, ``chapter2`` (25 curves), ``straight`` or
        ``file``.
    seed : int
        Seed of random roads and of the chapter-2 curve order.
    length_m : float
        Length of random and straight roads [m] (4000 in chapter 5).
    width_m : float
        Lane width [m] (Table 5.1: 2.5 or 3.5).
    psd_magnitude, psd_exponent, cutoff_cycles_per_m : float
        kappa, gamma, chi_cut of a random road (Table 5.1 caption: 5e-5, -2, 0.1).
    radius_m : float
        Radius of a curve_180 [m].
    direction : int
        1 left, -1 right (curve_180).
    straight_m : float
        Straights of curve_180 and chapter2 [m].
    path : str
        Road file for ``kind: file``.
    """

    kind: str = param('random', unit='', doc='road kind', choices=tuple(ROAD_GENERATORS))
    seed: int = param(0, unit='-', doc='road seed (random roads, chapter-2 curve order)')
    length_m: float = param(4000.0, unit='m', doc='length of random/straight roads')
    width_m: float = param(3.5, unit='m', doc='lane width W (Table 5.1: 2.5 or 3.5)')
    psd_magnitude: float = param(5.0e-5, unit='-', doc='kappa of eq. 4.24')
    psd_exponent: float = param(-2.0, unit='-', doc='gamma of eq. 4.24')
    cutoff_cycles_per_m: float = param(0.1, unit='cycles/m', doc='chi_cut of eq. 4.24')
    radius_m: float = param(94.0, unit='m', doc='curve_180 radius')
    direction: int = param(1, unit='-', doc='curve_180: 1 left, -1 right')
    straight_m: float = param(400.0, unit='m', doc='straights of curve_180 and chapter2')
    path: str = param('', unit='', doc='road file for kind file')

    def __post_init__(self) -> None:
        if self.kind not in ROAD_GENERATORS:
            raise ConfigError(f'unknown road kind {self.kind!r}; valid kinds: '
                              f'{", ".join(ROAD_GENERATORS)}')
        if self.kind == 'file' and not self.path:
            raise ConfigError('road kind "file" needs a path (road_path parameter / --road-file)')


def build_road(spec: RoadSpec) -> Road:
    """Make the road `spec` describes; its metadata records the spec and seed."""
    rng = np.random.default_rng(spec.seed)
    if spec.kind == 'random':
        params = RandomRoadParams(psd_magnitude=spec.psd_magnitude,
                                  psd_exponent=spec.psd_exponent,
                                  cutoff_cycles_per_m=spec.cutoff_cycles_per_m,
                                  width_m=spec.width_m)
        road = random_road(spec.length_m, params, rng=rng)
    elif spec.kind == 'curve_180':
        road = curve_180(spec.radius_m, spec.width_m, direction=spec.direction,
                         straight_in_m=spec.straight_m, straight_out_m=spec.straight_m)
    elif spec.kind == 'chapter2':
        road = chapter2_experiment(rng=rng, straight_m=spec.straight_m)
    elif spec.kind == 'straight':
        road = straight_road(spec.length_m, spec.width_m)
    else:
        road = read_road(spec.path)
    return road.with_metadata(seed=int(spec.seed), kind=spec.kind)
