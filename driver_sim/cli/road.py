# SPDX-License-Identifier: Apache-2.0
"""Generate a road (random PSD, 180-degree curve, chapter-2 experiment) and write it."""

from __future__ import annotations

import argparse

from driver_sim.cli.common import emit
from driver_sim.core.road_generators import ROAD_GENERATORS
from driver_sim.io.road_file import write_road
from driver_sim.io.road_spec import RoadSpec, build_road

__all__ = ['add_arguments', 'add_road_arguments', 'road_spec_from', 'run']


def add_road_arguments(p: argparse.ArgumentParser) -> None:
    """--road and its options (names as the road_server parameters)."""
    p.add_argument('--road', dest='road_kind', choices=ROAD_GENERATORS, default='random',
                   help='road kind (default %(default)s)')
    p.add_argument('--road-file', default='', help='road file for --road file')
    p.add_argument('--seed', type=int, default=0, help='road seed (and noise seed)')
    p.add_argument('--length-m', type=float, default=None,
                   help='road length [m] (default: enough for the run, or 4000)')
    p.add_argument('--width-m', type=float, default=3.5, help='lane width [m]')
    p.add_argument('--psd-magnitude', type=float, default=5.0e-5, help='kappa of eq. 4.24')
    p.add_argument('--psd-exponent', type=float, default=-2.0, help='gamma of eq. 4.24')
    p.add_argument('--cutoff-cycles-per-m', type=float, default=0.1,
                   help='chi_cut of the road filter [cycles/m] (Table 5.1: 0.1)')
    p.add_argument('--radius-m', type=float, default=94.0, help='curve_180 radius [m]')
    p.add_argument('--straight-m', type=float, default=400.0, help='straights [m]')


def road_spec_from(args: argparse.Namespace, *, length_m: float | None = None) -> RoadSpec:
    """RoadSpec from the options of `add_road_arguments`."""
    length = args.length_m if args.length_m is not None else (length_m or 4000.0)
    return RoadSpec(kind=args.road_kind, seed=args.seed, length_m=length, width_m=args.width_m,
                    psd_magnitude=args.psd_magnitude, psd_exponent=args.psd_exponent,
                    cutoff_cycles_per_m=args.cutoff_cycles_per_m, radius_m=args.radius_m,
                    straight_m=args.straight_m, path=args.road_file)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim road``."""
    add_road_arguments(p)
    p.add_argument('--out', required=True, help='road file to write (README: road file format)')
    p.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Write the road; print its summary."""
    road = build_road(road_spec_from(args))
    path = write_road(road, args.out)
    data = {'path': str(path), 'name': road.name, 'nodes': int(road.s_m.size),
            'length_m': road.length_m}
    emit(data, as_json=args.json,
         text=f'wrote {road.name} road ({road.s_m.size} nodes, {road.length_m:.0f} m) to {path}')
    return 0
