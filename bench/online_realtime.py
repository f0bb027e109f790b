# SPDX-License-Identifier: Apache-2.0
"""The online identifier's cost in a real-time trial, beside the 500 Hz loop with and
without it (issue 13, item 4); prints ONE JSON line.

Usage::

    PYTHONPATH=. .venv/bin/python bench/online_realtime.py [--length-m 2400]

The same real-time session (the typical virtual driver, one random Table 5.1-style track
at 20 m/s, 10 s warm-up) is run twice through the graph, without and then with
``online_identification: {}`` (G_I, tau' = 0.2 s, [2/2], every 10 s). For each run:

* CPU seconds of every node over the run (`ProcessGroup.cpu_seconds`: the identifier's fit
  worker included) and each node's share of the trial's wall time;
* the vehicle loop's own account (its last ``/diagnostics`` in the bag): 500 Hz ticks,
  overruns (steps integrated late and caught up) and stale ticks;
* with the identifier: the estimates published, the compute time per update (median,
  max) and how many updates were merged.

The machine may be shared: the load average is printed with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.bag import iter_raw, typestore
from driver_sim.online.identifier import load_estimates

REPO = Path(__file__).resolve().parents[1]


def _session(tmp: Path, length_m: float, online: bool) -> Path:
    path = tmp / f'rt_{"online" if online else "plain"}.yaml'
    path.write_text(textwrap.dedent(f"""\
        session: online_realtime_{'with' if online else 'without'}
        steering: virtual
        clock_mode: realtime
        driver: {REPO / 'params/drivers/typical.yaml'}
        vehicle: {REPO / 'params/vehicle.yaml'}
        warmup_s: 10.0
        trials:
          - {{track: 1, speed_mps: 20.0, width_m: 2.5,
              road: {{kind: random, seed: 11, length_m: {length_m}}}}}
        """) + ('online_identification: {}\n' if online else ''))
    return path


def _loop(bag: Path) -> dict[str, Any]:
    """The vehicle loop's own account, its last ``/diagnostics`` in the bag: ticks, overruns
    (steps integrated late, caught up after a hiccup) and stale ticks (a steer older than
    its watchdog allows)."""
    store = typestore()
    last: dict[str, str] = {}
    for topic, msgtype, _, raw in iter_raw(bag):
        if topic == '/diagnostics':
            for status in store.deserialize_cdr(raw, msgtype).status:
                if status.name == 'vehicle_dynamics':
                    last = {kv.key: kv.value for kv in status.values}
    ticks = int(last.get('ticks', 0))
    over = int(last.get('overruns', 0))
    return {'ticks': ticks, 'overruns': over,
            'overrun_fraction': round(over / ticks, 5) if ticks else None,
            'stale_ticks': int(last.get('stale_ticks', 0))}


def _run(tmp: Path, length_m: float, online: bool) -> dict[str, Any]:
    session = load_session(_session(tmp, length_m, online))
    runner = ExperimentRunner(session, tmp / ('online' if online else 'plain'))
    (outcome,) = runner.run()
    wall = outcome.wall_time_s
    cpu = {k: round(v, 1) for k, v in runner.cpu_seconds.items()}
    out: dict[str, Any] = {'trial_wall_s': round(wall, 1), 'cpu_s': cpu,
                           'cpu_share': {k: round(v / wall, 3) for k, v in cpu.items()},
                           'vehicle_loop': _loop(outcome.bag_path)}
    if online:
        est = load_estimates(outcome.bag_path)
        compute = np.array([e.compute_s for e in est])
        out['estimates'] = len(est)
        out['update_compute_s'] = {'median': round(float(np.median(compute)), 3),
                                   'max': round(float(compute.max()), 3)}
        out['merged_updates'] = int(max((e.merged_updates for e in est), default=0))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--length-m', type=float, default=2400.0,
                    help='track length (2400 m: 120 s at 20 m/s)')
    args = ap.parse_args()
    load = [round(os.getloadavg()[0], 2)]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        without = _run(tmp, args.length_m, online=False)
        load.append(round(os.getloadavg()[0], 2))
        with_id = _run(tmp, args.length_m, online=True)
    load.append(round(os.getloadavg()[0], 2))
    print(json.dumps({'bench': 'online_realtime', 'length_m': args.length_m,
                      'without_identifier': without, 'with_identifier': with_id,
                      'load_avg_1min': load}))


if __name__ == '__main__':
    main()
