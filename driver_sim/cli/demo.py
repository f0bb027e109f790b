# SPDX-License-Identifier: Apache-2.0
"""The main job: drive the demo session and summarise every trial."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from driver_sim.cli.common import emit
from driver_sim.core.closed_loop import simulate_closed_loop, summarize
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.road_generators import RandomRoadParams, random_road

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim demo``."""
    p.add_argument('--out', default='demo_out', help='directory for the demo output')
    p.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Simulate G_I {0.05, 5} at 20 and 40 m/s on a random road (offline)."""
    Path(args.out).mkdir(parents=True, exist_ok=True)
    road = random_road(5000.0, RandomRoadParams(), rng=np.random.default_rng(7))
    vdp = VirtualDriverParams(DriverParams('G_I', q_y=0.05, q_theta=5.0))
    rows = []
    for speed in (20.0, 40.0):
        result = simulate_closed_loop(road, vdp, speed_mps=speed, duration_s=100.0,
                                      rng=np.random.default_rng(1))
        rows.append({'speed_mps': speed, **summarize(result)})
    text = '\n'.join(f"G_I {{0.05, 5}} at {r['speed_mps']:g} m/s: RMS steer "
                     f"{r['rms_steer_deg']:.2f} deg, p95 |e| {r['p95_lateral_error_m']:.3f} m, "
                     f"p95 |heading error| {r['p95_heading_error_deg']:.2f} deg"
                     for r in rows)
    emit({'trials': rows}, as_json=args.json, text=text)
    return 0
