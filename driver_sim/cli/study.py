# SPDX-License-Identifier: Apache-2.0
"""``driver-sim study``: the chapter-5 programme with virtual subjects, end to end
(`driver_sim.study`: drive the Table 5.1 sessions, identify with the delay study, report)."""

from __future__ import annotations

import argparse
import sys

from driver_sim.cli.common import arg_type, emit
from driver_sim.core.driver_model import get_driver_model
from driver_sim.errors import ConfigError
from driver_sim.offline.batch import parse_delays

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim study``."""
    from driver_sim.study import STUDY_DELAYS_S, STUDY_MODELS

    p.add_argument('--out', default='study', help='bags, results.sqlite and report/ go here '
                   '(a re-run resumes)')
    p.add_argument('--via', choices=('offline', 'graph'), default='offline',
                   help='drive the tracks offline into bags of the recorder format, or '
                        'accelerated through the ROS graph')
    p.add_argument('--subjects', default='1,2,3,4,5',
                   help='Table 5.1 subjects (1: the novice of Table 5.4, 2-5 typical)')
    p.add_argument('--models', default=','.join(STUDY_MODELS),
                   help='models identified (the delay study of section 5.2)')
    p.add_argument('--delays', type=arg_type(parse_delays),
                   default=STUDY_DELAYS_S, help="tau' swept, e.g. 0.05:0.3:0.05")
    p.add_argument('--noise-order', default='2/2', help="noise model H' order")
    p.add_argument('--max-iterations', type=int, default=10, help='model/noise iterations')
    p.add_argument('--tracks', type=int, default=0,
                   help='only the first N fixed-speed tracks of each session (0: all 15)')
    p.add_argument('--workers', type=int, default=0, help='processes (0: one per core)')
    p.add_argument('--params', default='params', help='the params/ directory')
    p.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Run the study and print the time of each step."""
    from driver_sim.study import run_study

    models = [get_driver_model(m).name for m in args.models.split(',') if m.strip()]
    if not models:
        raise ConfigError('--models is empty; name at least one model, e.g. G_I')
    if args.tracks < 0 or args.workers < 0 or args.max_iterations < 1:
        raise ConfigError('--tracks and --workers must be >= 0 and --max-iterations >= 1')
    subjects = [s.strip() for s in args.subjects.split(',') if s.strip()]
    result = run_study(args.out, via=args.via, subjects=subjects, models=models,
                       delays_s=args.delays, noise_order=args.noise_order,
                       max_iterations=args.max_iterations, workers=args.workers,
                       params_dir=args.params, tracks_per_session=args.tracks,
                       progress=None if args.json else
                       (lambda line: print(line, file=sys.stderr, flush=True)))
    d = result.to_dict()
    t = d['times_s']
    emit(d, as_json=args.json,
         text=(f"{d['tracks']} tracks ({d['via']}), {d['fits']} fits ({d['flagged']} flagged, "
               f"{d['errors']} errors): drive {t['drive']:.0f} s, identify "
               f"{t['identify']:.0f} s, report {t['report']:.0f} s, total {t['total']:.0f} s"
               f"\nreport: {d['report']}"))
    return 1 if d['errors'] and d['errors'] == d['fits'] else 0
