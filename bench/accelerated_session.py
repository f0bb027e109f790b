# SPDX-License-Identifier: Apache-2.0
"""Wall time of a Table 5.1 session run accelerated (lock-step) with the virtual driver.

Prints one JSON line. Target (issue "ROS 2 node graph"): the full session (15 x 4 km,
40 min of driving) in <= 3 min on this 2-core machine. ``--trials N`` runs the first N
tracks and extrapolates from their measured simulated-to-wall ratio (start-up counted
once); ``--state-rate-hz 500`` records every 2 ms tick (the default records 100 Hz).

Usage: python bench/accelerated_session.py [--trials 15] [--session FILE]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.trial_data import load_trial

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--session', default=str(REPO / 'params/experiments/table5_1_session_02.yaml'))
    ap.add_argument('--trials', type=int, default=15)
    ap.add_argument('--state-rate-hz', type=float, default=100.0)
    ap.add_argument('--driver', default=str(REPO / 'params/drivers/typical.yaml'))
    args = ap.parse_args()
    full = load_session(args.session)
    session = full.replace(steering='virtual', clock_mode='accelerated', driver=args.driver,
                           state_rate_hz=args.state_rate_hz, trials=full.trials[:args.trials])
    with tempfile.TemporaryDirectory() as tmp:
        runner = ExperimentRunner(session, tmp)
        t0 = time.monotonic()
        outcomes = runner.run()
        wall = time.monotonic() - t0
        counts = load_trial(outcomes[0].bag_path).message_counts
    sim = sum(o.trial.duration_s for o in outcomes)
    trial_wall = sum(o.wall_time_s for o in outcomes)
    full_sim = sum(t.duration_s for t in full.trials)
    startup = wall - trial_wall
    print(json.dumps({
        'bench': 'accelerated_session', 'session': full.name, 'trials_run': len(outcomes),
        'state_rate_hz': args.state_rate_hz, 'sim_time_s': round(sim, 1),
        'wall_time_s': round(wall, 1), 'startup_and_teardown_s': round(startup, 1),
        'speedup_vs_real_time': round(sim / trial_wall, 2),
        'full_session_sim_s': round(full_sim, 1),
        'full_session_wall_s_projected': round(startup + full_sim * trial_wall / sim, 1),
        'target_full_session_wall_s': 180.0,
        'cpu_s_per_node': runner.cpu_seconds,
        'first_trial_message_counts': counts,
    }))


if __name__ == '__main__':
    main()
