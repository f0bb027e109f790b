# SPDX-License-Identifier: Apache-2.0
"""Online identification through the graph (issue 13): a Table 5.1 session, shortened, with
``online_identification:`` run accelerated leaves in its bag the estimates of the trial, the
last of which is `driver-sim identify`'s fit of that bag."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from ros_helpers import PARAMS, new_domain_id
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.bag import typestore
from driver_sim.offline.batch import make_jobs, run_job
from driver_sim.online.identifier import Estimate, load_estimates

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _table_5_1_session(tmp: Path, online: str) -> Path:
    """Table 5.1 session 2's first track (20 m/s, 2.5 m), 1.2 km instead of 4 km, driven
    accelerated by the typical virtual driver, with the online identifier."""
    doc = yaml.safe_load((PARAMS / 'experiments' / 'table5_1_session_02.yaml').read_text())
    doc.update(steering='virtual', clock_mode='accelerated',
               driver=str(PARAMS / 'drivers' / 'typical.yaml'),
               vehicle=str(PARAMS / 'vehicle.yaml'), trials=doc['trials'][:1])
    doc['road']['length_m'] = 1200.0
    doc['online_identification'] = yaml.safe_load(online)
    path = tmp / 'session.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def _independent_estimates(bag: Path) -> list:
    store = typestore()
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        reader.typestore = store
        conns = [c for c in reader.connections if c.topic == '/driver_estimate']
        return [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in
                reader.messages(connections=conns)]


def test_a_table_5_1_trial_identified_online_ends_with_the_offline_fit(tmp_path):
    session = load_session(_table_5_1_session(tmp_path, textwrap.dedent("""\
        {models: [G_I, G_II], update_period_s: 10.0}""")))
    [outcome] = ExperimentRunner(session, tmp_path / 'out', domain_id=new_domain_id()).run()
    bag = outcome.bag_path
    raw = _independent_estimates(bag)
    estimates = [Estimate.from_message(m) for m in raw]
    def key(e):
        return (e.stamp_s, e.final, e.model)

    assert [repr(e) for e in load_estimates(bag)] == [repr(e) for e in sorted(estimates, key=key)]
    t0 = min(e.stamp_s for e in estimates) - 20.0       # the first update: warm-up + 10 s
    for model in ('G_I', 'G_II'):
        mine = sorted((e for e in estimates if e.model == model), key=lambda e: e.update)
        # warm-up 10 s, updates at 20, 30, 40, 50 s of the 60 s trial, then the final
        assert [round(e.stamp_s - t0, 3) for e in mine[:-1]] == [20.0, 30.0, 40.0, 50.0]
        assert [e.update for e in mine] == [0, 1, 2, 3, 4]
        assert mine[-1].final and not any(e.final for e in mine[:-1])
        assert mine[0].flags[:1] == ('too_little_data',)   # 10 s of data: said, not fitted
        assert all(e.ok for e in mine[1:]), [e.message for e in mine]
        assert mine[-1].samples > mine[1].samples
        # the final estimate is `driver-sim identify`'s fit of the bag, to the digit
        [row] = run_job(make_jobs([bag], [model], [0.2], sweep=False)[0])
        assert row['status'] in ('ok', 'flagged'), row.get('message')
        final = mine[-1].parameters
        for name in final:
            assert final[name] == row[name], (model, name)
        assert mine[-1].xi_upsilon_deg == pytest.approx(row['xi_upsilon_deg'], rel=1e-12)
        assert all(e.noise_order == (2, 2) for e in mine[1:])
        assert all(e.delay_s == 0.2 for e in mine[1:])


def _lines_until(proc: subprocess.Popen, text: str, *, deadline_s: float) -> list[str]:
    """`proc`'s stdout lines up to the first containing `text` (or the deadline)."""
    lines: list[str] = []
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        ready, _, _ = select.select([proc.stdout], [], [], max(end - time.monotonic(), 0.0))
        if not ready:
            break
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line.rstrip('\n'))
        if text in line:
            break
    return lines


def test_watch_shows_the_trial_and_the_estimates_live_and_the_run_does_not_need_it(tmp_path):
    """`driver-sim watch --plain` beside a running session (both real processes)."""
    session = _table_5_1_session(tmp_path, '{models: [G_I], update_period_s: 10.0}')
    domain = new_domain_id()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=str(tmp_path / 'ros_log'))
    exe = str(Path(sys.prefix) / 'bin' / 'driver-sim')
    # started as a shell starts a background job: SIGINT ignored (a fresh-clone run under
    # nohup found watch deaf to Ctrl-C); it must still leave on SIGINT
    watch = subprocess.Popen([exe, 'watch', '--domain-id', str(domain), '--plain',
                              '--duration-s', '300'], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        run = subprocess.run([exe, 'experiment', 'run', str(session), '--out',
                              str(tmp_path / 'out'), '--domain-id', str(domain)], env=env,
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        seen = _lines_until(watch, 'G_I final', deadline_s=60.0)   # its line, then leave
    finally:
        watch.send_signal(signal.SIGINT)
        out, err = watch.communicate(timeout=30)     # leaves at once (--duration-s is 300)
    assert watch.returncode == 0, err[-2000:]
    lines = seen + out.splitlines()
    out = '\n'.join(lines)
    assert any(line.startswith('table5_1_session_02 trial 1/1 (track 1, 20 m/s, 2.5 m)')
               and 'p95 |e|' in line and 'out of lane' in line for line in lines), out
    assert any('G_I update 0' in line and 'too_little_data' in line for line in lines), out
    assert any('G_I update 1' in line and 'q_y' in line and '+-' in line for line in lines), out
    [final] = [line for line in lines if 'G_I final' in line]
    bag = next((tmp_path / 'out' / 'table5_1_session_02').glob('trial_00*'))
    last = load_estimates(bag)[-1]
    assert f"q_y {last.parameters['q_y']:.4g}" in final
