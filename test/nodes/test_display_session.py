# SPDX-License-Identifier: Apache-2.0
"""Human-steered sessions with the display through the experiment runner, as real processes.

The display renders offscreen (p3tinydisplay) and desk mode takes its events from a script
(`driver_sim.display.desk_script`): a closed-loop preview follower moves the pointer, so
``steer_cmd`` comes from the same DeskInput -> InputSampler -> steer_cmd path as a person's
mouse, and a scripted ``close`` stands in for the window's close button.
"""

from __future__ import annotations

import json
import os
import textwrap
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import PARAMS, new_domain_id, nodes_started_by

from driver_sim.cli import main
from driver_sim.experiment.runner import EXIT_ABORTED, ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.bag import read_bag_metadata
from driver_sim.io.results_store import ResultsStore
from driver_sim.io.trial_data import load_trial
from driver_sim.sim.vehicle_scheduler import FRAME_LEAD

pytestmark = pytest.mark.ros

_ROAD = '{kind: random, length_m: 110.0, cutoff_cycles_per_m: 0.1, psd_magnitude: 5.0e-5, ' \
        'psd_exponent: -2.0}'


def _files(tmp: Path, script: str, lengths_m: tuple[float, ...] = (110.0, 110.0)) -> Path:
    (tmp / 'script.yaml').write_text(textwrap.dedent(script))
    (tmp / 'display.yaml').write_text(textwrap.dedent(f"""\
        driver_display:
          ros__parameters:
            width_px: 320
            height_px: 180
            frame_rate_hz: 50.0
            countdown_s: 0.5
            desk_script: {tmp / 'script.yaml'}
        """))
    rows = '\n'.join(f'  - {{track: {k + 1}, speed_mps: 15.0, width_m: 3.5, '
                     f'road: {{seed: {3101 + k}, length_m: {length}}}}}'
                     for k, length in enumerate(lengths_m))
    session = tmp / 'session.yaml'
    session.write_text(f"""\
session: desk_offscreen
steering: human
clock_mode: realtime
display: offscreen
input: desk
audio: none
display_params: {tmp / 'display.yaml'}
vehicle: {PARAMS / 'vehicle.yaml'}
warmup_s: 1.0
road: {_ROAD}
trials:
{rows}
""")
    return session


def test_a_desk_session_offscreen_completes_records_frame_timing_and_identifies(tmp_path):
    session = load_session(_files(tmp_path, """\
        follow: {preview_s: 1.2, gain_rad_per_m: 0.3, heading_gain_rad_per_rad: 0.3}
        """, lengths_m=(225.0, 60.0)))    # identify needs >= 13 s after the warm-up
    runner = ExperimentRunner(session, tmp_path / 'out', domain_id=new_domain_id())
    outcomes = runner.run()
    assert [o.outcome for o in outcomes] == ['completed', 'completed']
    assert runner.aborted is None and not nodes_started_by(os.getpid())
    assert runner.steer_publishers == ['driver_display']     # one human input, no CAN node
    assert not any(n.name.startswith('can_') for n in runner.processes.nodes)
    for o in outcomes:
        data = load_trial(o.bag_path)
        assert data.metadata.outcome == 'completed'
        frames = data.stream('frame_timing')
        shown = np.isfinite(frames['state_age_s'])
        duration = o.trial.duration_s
        assert frames['time_s'].size > 5.0 * duration    # 50 Hz aimed at; 16 Hz at a load of 13
        # a frame shows a state no later than its presentation, but a desk frame steps the
        # vehicle at once, up to FRAME_LEAD steps ahead of the wall clock (README, real
        # time): a fresh-clone run saw ages just below 0
        lead_s = FRAME_LEAD / session.rate_hz
        assert np.all(frames['state_age_s'][shown] > -lead_s - 1e-4), \
            np.min(frames['state_age_s'][shown])
        vs, steer = data.stream('vehicle_state'), data.stream('steer_cmd')
        assert not vs['steer_input_stale'][0]          # started on a live desk input
        # the recorder matched the display's steer_cmd before the trial began (the topic
        # table's steering source): CI once had steer_cmd only from t = 1.68 s
        assert steer['time_s'][0] <= vs['time_s'][0] + 0.1
        assert np.all(steer['source'] == 0)           # SOURCE_HUMAN, from the display
        assert np.mean(steer['stale']) < 0.25          # frames may stall under load
        assert np.ptp(steer['steer_wheel_angle_rad']) > 0.005        # the follower steered
        err = data.stream('lateral_error')
        kept = ~err['warmup'].astype(bool)
        e = err['lateral_error_m'][kept]     # ... and stayed on the road (closed loop through
        assert np.max(np.abs(e)) < 2.5 and np.sqrt(np.mean(e ** 2)) < 1.0   # 16-50 Hz frames)
        assert o.display and float(o.display['rate_hz']) > 0.0     # the summary has it
    store = tmp_path / 'r.sqlite'
    code = main(['identify', str(outcomes[0].bag_path), '--store', str(store), '--workers',
                 '1', '--json'])
    assert code == 0                                   # a fit (flagged or not) came out
    rows = list(ResultsStore(store, readonly=True).rows())
    assert len(rows) == 1 and rows[0]['status'] in ('ok', 'flagged')
    print('identification of the scripted desk driver:', {k: rows[0][k] for k in rows[0]
                                                          if k not in ('params_json',)})


def test_closing_the_window_mid_trial_aborts_keeps_the_bag_and_stops_every_node(
        tmp_path, capsys):
    session = _files(tmp_path, """\
        events:
          - {trial: 0, t_s: 1.5, kind: close}
        """)
    code = main(['experiment', 'run', str(session), '--out', str(tmp_path / 'out'),
                 '--domain-id', str(new_domain_id()), '--json'])
    assert code == EXIT_ABORTED
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary['aborted'] is True and len(summary['trials']) == 1      # trial 1 not run
    row = summary['trials'][0]
    assert row['outcome'] == 'aborted' and 'window was closed' in row['abort_reason']
    assert not nodes_started_by(os.getpid())                       # every node stopped
    bag = Path(row['bag'])
    meta = read_bag_metadata(bag).trial                 # closed cleanly, readable
    assert meta is not None and meta.outcome == 'aborted'
    assert 'window was closed' in meta.abort_reason
    data = load_trial(bag)
    vs = data.stream('vehicle_state')
    assert 0.5 < vs['time_s'][-1] - vs['time_s'][0] < 6.0    # stopped mid-trial (7.3 s)
    assert data.stream('frame_timing')['time_s'].size > 0
