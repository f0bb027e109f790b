# SPDX-License-Identifier: Apache-2.0
"""The main job: drive the demo session through the ROS 2 graph and summarise it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from driver_sim.errors import ConfigError

__all__ = ['add_arguments', 'find_params_file', 'run']


def find_params_file(relative: str) -> Path:
    """`relative` (e.g. ``params/experiments/demo.yaml``) in the working directory, the
    source tree or the installed package's share directory."""
    here = Path(__file__).resolve()
    for root in (Path.cwd(), here.parents[2], Path(sys.prefix) / 'share' / 'driver_sim'):
        if (root / relative).exists():
            return root / relative
    raise ConfigError(f'cannot find {relative}; run from the repository or reinstall')


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim demo``."""
    p.add_argument('--session', default=None,
                   help='session file (default params/experiments/demo.yaml)')
    p.add_argument('--out', default='demo_out', help='output directory (default %(default)s)')
    p.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Run the demo session accelerated with the typical virtual driver and summarise."""
    from driver_sim.cli import experiment

    session = args.session or str(find_params_file('params/experiments/demo.yaml'))
    ns = argparse.Namespace(session=session, out=args.out, clock=None, steering=None,
                            driver=None, trials=None, storage='mcap', domain_id=None,
                            json=args.json)
    return experiment.run(ns)
