# SPDX-License-Identifier: Apache-2.0
"""Identify driver models from recorded trials (Odhams 2006, ch. 4 direct method, ch. 5)."""

from __future__ import annotations

import argparse
import sys

from driver_sim.cli.common import Progress, arg_type, emit
from driver_sim.core.driver_model import DRIVER_MODELS, get_driver_model
from driver_sim.errors import ConfigError
from driver_sim.io.bag_paths import find_bags
from driver_sim.io.results_store import ResultsStore
from driver_sim.offline.batch import (
    make_jobs,
    parse_delays,
    parse_noise_order,
    run_batch,
    split_free_speed,
)

__all__ = ['EXIT_ALL_FAILED', 'EXIT_SOME_FAILED', 'add_arguments', 'run']

#: Exit codes: 0 every job gave a fit (flagged ones included), 2 bad arguments or input
#: (nothing run), 3 some jobs failed (error rows), 4 every job failed.
EXIT_SOME_FAILED = 3
EXIT_ALL_FAILED = 4

EXIT_CODES_HELP = ('exit status: 0 every job gave a fit (flagged included); 2 bad arguments or '
                   'input, nothing run; 3 some jobs failed (error rows in the store); 4 every '
                   'job failed')


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim identify``."""
    p.epilog = EXIT_CODES_HELP
    p.add_argument('bags', nargs='+', metavar='BAG_OR_DIR', help='bags, or directories of bags')
    p.add_argument('--models', default='G_I',
                   help=f'comma-separated models ({",".join(DRIVER_MODELS)}; default G_I)')
    g = p.add_mutually_exclusive_group()
    g.add_argument('--delay-s', type=float, default=None, help="fixed tau' [s] (default 0.2)")
    g.add_argument('--delays', default=None, type=arg_type(parse_delays),
                   help="sweep tau' over a list: 0.1,0.2 or 0.05:0.3:0.05 (section 5.2)")
    g.add_argument('--search-delays', default=None, type=arg_type(parse_delays),
                   help="choose tau' among these by shifting at every point (eq. 4.17)")
    p.add_argument('--noise-order', default='2/2', type=arg_type(parse_noise_order),
                   help="noise model H'=C/A order nc/na (2/2, 4/4, 5/5), aic, bic or white")
    p.add_argument('--max-iterations', type=int, default=10,
                   help='model/noise iterations (thesis: 10 in chapter 5)')
    p.add_argument('--workers', type=int, default=0, help='processes (default: one per core)')
    p.add_argument('--scheduler', default=None,
                   help='run on a Dask cluster at this address (tcp://host:8786)')
    p.add_argument('--store', default='results.sqlite', help='results database (resumable)')
    p.add_argument('--allow-applied-steer', action='store_true',
                   help='fit the angle the vehicle applied when a bag has no steer_cmd of the '
                        'accepted source (else an error row); such fits are flagged '
                        'applied_steer')
    p.add_argument('--json', action='store_true', help='one JSON line at the end')


class _JobProgress:
    """run_batch's ``progress(done, total, elapsed)`` into the one Progress bar."""

    def __init__(self) -> None:
        self.bar: Progress | None = None

    def __call__(self, done: int, total: int, _elapsed: float) -> None:
        if self.bar is None:
            self.bar = Progress(total, unit='jobs', label='identify')
        self.bar(done)


def run(args: argparse.Namespace) -> int:
    """Build the jobs, run the ones not in the store, report."""
    models = [get_driver_model(m).name for m in args.models.split(',') if m.strip()]
    if not models:
        raise ConfigError('--models is empty; name at least one model, e.g. G_I')
    sweep = args.delays is not None
    search = args.search_delays is not None
    if sweep:
        delays = args.delays
    elif search:
        delays = args.search_delays
    else:
        delays = (0.2 if args.delay_s is None else args.delay_s,)
    found = find_bags(args.bags)
    for path, why in found.ignored:
        print(f'ignoring {path}: {why}', file=sys.stderr)
    bags, free = split_free_speed(found.bags)
    if free and not args.json:
        print(f'skipping {len(free)} free-speed trial(s) (no single speed; see driver-sim '
              f'speed-choice): {", ".join(str(b) for b in free)}', file=sys.stderr)
    jobs = make_jobs(bags, models, delays, sweep=sweep, search=search,
                     noise_order=args.noise_order, max_iterations=args.max_iterations,
                     allow_applied_steer=args.allow_applied_steer)
    store = ResultsStore(args.store)     # refuses an unwritable store before any fit
    try:
        summary = run_batch(jobs, store, workers=args.workers, scheduler=args.scheduler,
                            progress=None if args.json else _JobProgress())
        keys: set[str] = set()
        for job in jobs:
            keys.update(job.keys())
        doubtful = [r for r in store.rows() if r['job_key'] in keys
                    and r['status'] in ('flagged', 'error')]
    finally:
        store.close()
    data = {'bags': len(bags), 'jobs': summary.jobs, 'skipped_done': summary.skipped,
            'rows_written': summary.rows, 'errors': summary.errors,
            'flagged': summary.flagged, 'wall_time_s': summary.wall_time_s,
            'crashed_workers': summary.crashed_workers, 'store': args.store,
            'skipped_free_speed': [str(b) for b in free],
            'ignored_files': [str(p) for p, _ in found.ignored],
            'doubtful': [{'bag': r['bag_path'], 'model': r['model'], 'delay_s': r['delay_s'],
                          'status': r['status'], 'flags': r['flags'],
                          'message': (r['message'] or '').splitlines()[:1]}
                         for r in doubtful]}
    lines = [f'{summary.jobs} jobs ({summary.skipped} already in {args.store}): '
             f'{summary.rows} results, {summary.flagged} flagged, {summary.errors} errors, '
             f'{summary.wall_time_s:.1f} s']
    for r in doubtful:    # name every doubtful fit and why
        why = r['flags'] if r['status'] == 'flagged' else \
            ((r['message'] or '').splitlines() or [''])[0]
        lines.append(f"  {r['status']:<7} {r['model']:<6} tau'={r['delay_s']:.2f} "
                     f"{r['bag_path']}: {why}")
    emit(data, as_json=args.json, text='\n'.join(lines))
    failed = {r['job_key'] for r in doubtful if r['status'] == 'error'}
    if keys and failed == keys:
        return EXIT_ALL_FAILED
    return EXIT_SOME_FAILED if failed else 0
