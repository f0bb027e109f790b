# SPDX-License-Identifier: Apache-2.0
"""Watch a running session: trial, time, speed, p95 lateral error, time out of lane and the
online estimates as they converge (issue 13).

Attaches to the run's ROS_DOMAIN_ID (the runner prints it) as one more participant,
localhost only, subscribing best effort: it holds up nothing, and nothing needs it. A live
table in a terminal (rich); ``--plain`` prints a line per change instead (logs, pipes).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import time

from driver_sim.errors import ConfigError
from driver_sim.online.watch_view import WatchState

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim watch``."""
    p.add_argument('--domain-id', type=int, default=None,
                   help="the run's ROS_DOMAIN_ID (printed by `driver-sim experiment run`; "
                        'default: $ROS_DOMAIN_ID)')
    p.add_argument('--duration-s', type=float, default=0.0, metavar='S',
                   help='stop after S s of wall time (0: until Ctrl-C)')
    p.add_argument('--plain', action='store_true',
                   help='a text line per change instead of the live table')


def run(args: argparse.Namespace) -> int:
    """Attach and show until Ctrl-C, SIGTERM (or --duration-s)."""
    def interrupt(_signum: int, _frame: object) -> None:
        raise KeyboardInterrupt

    # explicitly: a process started in the background inherits SIGINT ignored
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, interrupt)
    from driver_sim.experiment.domains import check_domain_id
    from driver_sim.experiment.processes import use_localhost_dds

    domain = args.domain_id if args.domain_id is not None else os.environ.get('ROS_DOMAIN_ID')
    if domain is None:
        raise ConfigError('give --domain-id (the run prints ROS_DOMAIN_ID=N when it starts) '
                          'or set ROS_DOMAIN_ID')
    try:
        domain_id = check_domain_id(int(domain))
    except ValueError:
        raise ConfigError(f'ROS_DOMAIN_ID must be an integer, got {domain!r}') from None
    if not (args.duration_s >= 0.0):
        raise ConfigError(f'--duration-s must be >= 0, got {args.duration_s!r}')
    use_localhost_dds(os.environ)
    from driver_sim.experiment.watch_node import attach

    state = WatchState()
    end = time.monotonic() + args.duration_s if args.duration_s > 0 else float('inf')
    with contextlib.suppress(KeyboardInterrupt):      # Ctrl-C: leave
        attach(domain_id, state, _plain if args.plain else _live, end)
    return 0


def _plain(node: object, state: WatchState, end: float) -> None:
    shown: list[str] = []
    last_header = 0.0
    while time.monotonic() < end:
        node.spin(0.2)               # type: ignore[attr-defined]
        lines = state.lines()
        now = time.monotonic()
        for line in lines[1:]:
            if line not in shown:
                print(line, flush=True)
                shown.append(line)
        if now - last_header >= 5.0 and state.trial_index >= 0:
            print(lines[0], flush=True)
            last_header = now


def _live(node: object, state: WatchState, end: float) -> None:
    from rich.console import Console
    from rich.live import Live

    console = Console(file=sys.stdout)
    with Live(state.table(), console=console, refresh_per_second=4) as live:
        while time.monotonic() < end:
            node.spin(0.25)          # type: ignore[attr-defined]
            live.update(state.table())
