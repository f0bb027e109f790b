# SPDX-License-Identifier: Apache-2.0
"""Run an experiment session: the node graph as processes, one bag per trial.

Exit status: 0 every trial completed; 2 bad arguments or session file (one line naming the
key; also ``display: window`` where no window can be opened), a node failing; 3 the subject
aborted the session (Esc or the display window closed: the bags so far are kept, the
aborted trial's marked ``aborted``); 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
from typing import Any

from driver_sim.analysis.trial_summary import trial_summary
from driver_sim.cli.common import emit
from driver_sim.errors import ConfigError, DriverSimError
from driver_sim.experiment.session import STEERING_SOURCES, load_session
from driver_sim.io.bag import STORAGES
from driver_sim.io.params_file import params_for, vehicle_from_mapping
from driver_sim.io.trial_data import load_trial

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim experiment``."""
    sub = p.add_subparsers(dest='action', metavar='ACTION', required=True)
    r = sub.add_parser('run', help='run a session (params/experiments/*.yaml)')
    r.add_argument('session', help='session file')
    r.add_argument('--out', default='out', help='output directory (default %(default)s)')
    r.add_argument('--clock', choices=('realtime', 'accelerated'), default=None,
                   help='override the session\'s clock mode')
    r.add_argument('--steering', choices=STEERING_SOURCES, default=None,
                   help='override who steers')
    r.add_argument('--driver', default=None, help='override the virtual driver preset')
    r.add_argument('--speed-choice', metavar='YAML', default=None,
                   help='speed choice of the virtual driver in free-speed trials '
                        '(params/drivers/speed_choice_table_2_1.yaml)')
    r.add_argument('--trials', type=int, default=None, help='run only the first N trials')
    r.add_argument('--max-duration-s', type=float, default=None, metavar='S',
                   help='end each free-speed trial (speed_mps: 0) after S s of simulated '
                        "time instead of the session's max_duration_s (a quick check of a "
                        'set-up on part of a long course)')
    r.add_argument('--storage', choices=tuple(STORAGES), default='mcap', help='bag storage')
    r.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID (random)')
    r.add_argument('--stall-timeout-s', type=float, default=None, metavar='S',
                   help="fail when a trial's simulated time stops advancing for S s of wall "
                        "time, naming the node that does not answer (default: the session's "
                        'stall_timeout_s, 30 s)')
    r.add_argument('--json', action='store_true', help='one JSON line at the end')
    r.epilog = ('exit status: 0 every trial completed; 2 bad arguments or session (e.g. '
                'display: window with no display); 3 aborted by the subject (Esc or window '
                'closed; bags kept, the trial marked aborted); 130 interrupted')


def run(args: argparse.Namespace) -> int:
    """Run the session and print a summary per trial."""
    from driver_sim.experiment.runner import EXIT_ABORTED, ExperimentRunner

    session = load_session(args.session)
    changes = {k: v for k, v in (('clock_mode', args.clock), ('steering', args.steering),
                                 ('driver', args.driver),
                                 ('speed_choice', args.speed_choice),
                                 ('stall_timeout_s', args.stall_timeout_s)) if v is not None}
    trials = session.trials if args.trials is None else session.trials[:args.trials]
    if args.max_duration_s is not None:
        limit = args.max_duration_s
        if not (math.isfinite(limit) and limit > 0.0):
            raise ConfigError(f'--max-duration-s must be a number > 0 [s], got {limit!r}')
        trials = tuple(dataclasses.replace(t, max_duration_s=limit) if t.speed_mps <= 0.0
                       else t for t in trials)
    if trials is not session.trials:
        changes['trials'] = trials
    session = session.replace(**changes) if changes else session
    runner = ExperimentRunner(session, args.out, domain_id=args.domain_id,
                              storage=args.storage,
                              progress=None if args.json else print)
    outcomes = runner.run()
    vehicle = vehicle_from_mapping(params_for(session.vehicle), source=session.vehicle)
    rows = []
    lines = []
    for o in outcomes:
        try:
            summary = trial_summary(load_trial(o.bag_path),
                                    vehicle_width_m=vehicle.vehicle_width_m)
        except DriverSimError as err:    # an aborted trial's bag may hold too little
            if o.outcome != 'aborted':
                raise
            summary = {'summary_error': str(err)}
        row = {'trial': o.trial.index, 'track': o.trial.track,
               'speed_mps': o.trial.speed_mps, 'width_m': o.trial.width_m,
               'bag': str(o.bag_path), 'wall_time_s': o.wall_time_s, 'outcome': o.outcome,
               'abort_reason': o.abort_reason, 'display': o.display, **summary}
        rows.append(row)
        lines.append(_trial_line(row))
    total = sum(o.wall_time_s for o in outcomes)
    aborted = runner.aborted is not None
    lines.append(f'{len(rows)} trials in {total:.1f} s wall; bags under '
                 f'{Path(args.out) / session.name}'
                 + (f'; SESSION ABORTED by the subject (exit {EXIT_ABORTED})' if aborted
                    else ''))
    emit({'session': session.name, 'trials': rows, 'wall_time_s': total,
          'aborted': aborted}, as_json=args.json, text='\n'.join(lines))
    return EXIT_ABORTED if aborted else 0


def _trial_line(r: dict[str, Any]) -> str:
    """One trial of the printed summary (with the display's rate and delay, if any)."""
    head = f"track {r['track']:2d}"
    if 'mean_speed_mps' in r:
        text = (f"{head} at {r['mean_speed_mps']:4.1f} m/s"
                f"{'' if r['speed_mps'] else ' (free)'}, {r['width_m']:.1f} m: "
                f"RMS steer {r['rms_steer_deg']:5.2f} deg, p95 |e| "
                f"{r['p95_lateral_error_m']:.3f} m, buzzer {r['buzzer_time_s']:5.1f} s")
    else:
        text = f"{head}: no summary ({r.get('summary_error', '')})"
    text += f"  ({r['wall_time_s']:.1f} s wall) -> {r['bag']}"
    if r['outcome'] == 'aborted':
        text += f"  ABORTED: {r['abort_reason']}"
    d = r.get('display') or {}
    if d:
        warn = 'WARNING ' if int(d.get('level', 0)) else ''
        text += (f"\n    display: {warn}{d.get('message', '')}; state age p95 "
                 f"{float(d.get('state_age_p95_ms', 'nan')):.1f} ms")
    return text
