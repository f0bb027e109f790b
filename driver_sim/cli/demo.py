# SPDX-License-Identifier: Apache-2.0
"""The main job: drive the demo session through the ROS 2 graph (identifying the driver
online as it drives), identify it offline, and re-drive each identified driver over its
recording (derived-model validation, section 6.3.2)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from driver_sim.cli.common import emit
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
    p.add_argument('--model', default='G_I', help='model to identify (default %(default)s)')
    p.add_argument('--seeds', type=int, default=10,
                   help='re-drives per identified driver (default %(default)s)')
    p.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Run the demo session accelerated with the typical virtual driver; identify it."""
    from driver_sim.analysis.trial_summary import trial_summary
    from driver_sim.experiment.runner import ExperimentRunner
    from driver_sim.experiment.session import load_session
    from driver_sim.io.results_store import ResultsStore
    from driver_sim.io.trial_data import load_trial
    from driver_sim.offline.batch import make_jobs, run_batch

    session = load_session(args.session or find_params_file('params/experiments/demo.yaml'))
    say = (lambda _line: None) if args.json else print
    outcomes = ExperimentRunner(session, args.out, progress=say).run()
    trials = []
    for o in outcomes:
        summary = trial_summary(load_trial(o.bag_path))
        trials.append({'track': o.trial.track, 'speed_mps': o.trial.speed_mps,
                       'bag': str(o.bag_path), **summary})
    say('')
    for t in trials:
        say(f"track {t['track']} at {t['speed_mps']:g} m/s: RMS steer {t['rms_steer_deg']:.2f} "
            f"deg, p95 |lateral error| {t['p95_lateral_error_m']:.3f} m, out of lane "
            f"{t['buzzer_time_s']:.1f} s, bag {t['bag']}")
    store_path = Path(args.out) / session.name / 'results.sqlite'
    store = ResultsStore(store_path)
    jobs = make_jobs([o.bag_path for o in outcomes], [args.model], [0.2], sweep=False)
    run_batch(jobs, store, workers=0)
    fits = [r for r in store.rows() if r['model'] == args.model and r['delay_s'] == 0.2]
    store.close()
    say(f"\nidentified {args.model} (tau' = 0.2 s, [2/2] noise model) vs the true driver:")
    for r in fits:
        truth = json.loads(r['truth_json'] or '{}')
        if r['status'] == 'error':
            say(f"  track {r['track']}: failed: {r['message']}")
            continue
        flags = '' if r['status'] == 'ok' else f" [{r['flags']}]"
        say(f"  track {r['track']} at {r['speed_mps']:g} m/s: q_y = {r['q_y']:.3f} +- "
            f"{r['se_q_y']:.3f} (true {truth.get('q_y')}), q_theta = {r['q_theta']:.1f} +- "
            f"{r['se_q_theta']:.1f} (true {truth.get('q_theta')}), Xi(upsilon) = "
            f"{r['xi_upsilon_deg']:.2f} deg{flags}")
    online = _online_vs_offline(fits, args.model, say)
    reruns = _rerun(fits, args.seeds, say)
    say(f'results store: {store_path}')
    if args.json:
        emit({'session': session.name, 'trials': trials, 'fits': fits, 'online': online,
              'reruns': reruns}, as_json=True, text='')
    return 0


def _online_vs_offline(fits: list[dict[str, Any]], model: str,
                       say: Callable[[str], None]) -> list[dict[str, Any]]:
    """Each bag's online estimates of `model` (if the session identified it online): how
    they converged, and whether the final one is the offline fit."""
    from driver_sim.online.identifier import load_estimates

    out = []
    for r in fits:
        if r['status'] == 'error':
            continue
        est = [e for e in load_estimates(r['bag_path']) if e.model == model and e.ok]
        if not est:
            continue
        final = est[-1]
        same = final.final and all(final.parameters[k] == r[k] for k in final.parameters)
        path = ', '.join(f"{e.stamp_s - e.data_start_s:.0f} s: {e.parameters['q_y']:.3f}"
                         for e in est[:-1])
        if not out:
            say(f'\nonline estimates of {model} while each trial ran (q_y after N s of data '
                'past the warm-up):')
        say(f"  track {r['track']}: {path}; final q_y = {final.parameters['q_y']:.3f}, "
            f"q_theta = {final.parameters['q_theta']:.1f} "
            f"({'the offline fit exactly' if same else 'DIFFERS from the offline fit'})")
        out.append({'track': r['track'], 'updates': len(est), 'final_equals_offline': same})
    return out


def _rerun(fits: list[dict[str, Any]], seeds: int,
           say: Callable[[str], None]) -> list[dict[str, Any]]:
    """Derived-model validation of each fit (``offline.rerun``)."""
    from driver_sim.io.trial_data import load_trial
    from driver_sim.offline.rerun import CRITERION, rerun_fit

    rows = []
    say(f'\nre-driven in closed loop over {seeds} seeds (section 6.3.2; {CRITERION}):')
    for r in fits:
        if r['status'] == 'error':
            continue
        rr = rerun_fit(r, load_trial(r['bag_path']), seeds=seeds)
        lo, sd = rr.spread('p95_lateral_error_m')
        say(f"  track {r['track']}: {rr.verdict}: p95 |e| recorded "
            f"{rr.recorded['p95_lateral_error_m']:.3f} m vs {lo:.3f} +- {sd:.3f} m, RMS steer "
            f"{rr.recorded['rms_steer_deg']:.2f} vs {rr.spread('rms_steer_deg')[0]:.2f} deg"
            + (f" ({'; '.join(rr.outside)})" if rr.outside else ''))
        rows.append({'track': r['track'], **rr.row()})
    return rows
