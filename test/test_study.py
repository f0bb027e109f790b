# SPDX-License-Identifier: Apache-2.0
"""`driver-sim study`: the chapter-5 programme end to end with virtual subjects (issue 13,
item 5). The whole programme is timed in bench/ (README "Benchmarks"); here one track of
two subjects, so every step runs: bags in the recorder's format read back by the offline
reader, fits in the store, the report, and a re-run that resumes instead of redoing."""

from __future__ import annotations

import json

import pytest

from driver_sim.cli import main
from driver_sim.io.results_store import ResultsStore
from driver_sim.io.trial_data import load_trial
from driver_sim.study import run_study, subject_driver


@pytest.fixture(scope='module')
def small_study(tmp_path_factory):
    out = tmp_path_factory.mktemp('study')
    result = run_study(out, subjects=['1', '2'], models=['G_I', 'G_II'], delays_s=(0.2,),
                       tracks_per_session=1, workers=2)
    return out, result


def test_each_subject_drives_its_two_sessions_as_table_5_1_and_table_5_4_say(small_study):
    out, result = small_study
    assert len(result.bags) == 4             # subjects 1, 2: sessions 1, 6 and 2, 7
    by_session = {}
    for bag in result.bags:
        data = load_trial(bag)
        info = data.metadata
        by_session[info.session] = (info.subject, data.metadata.driver['truth'])
        assert info.track == 1 and info.speed_mps > 0.0 and info.warmup_s == 10.0
        assert data.stream('steer_cmd')['time_s'].size > 1000   # 4 km at 20-30 m/s, 20 Hz
    assert sorted(by_session) == ['table5_1_session_01', 'table5_1_session_02',
                                  'table5_1_session_06', 'table5_1_session_07']
    novice, typical = by_session['table5_1_session_01'][1], by_session['table5_1_session_02'][1]
    assert by_session['table5_1_session_06'][0] == '1'
    assert (novice['model'], novice['q_y']) == ('G_II', 0.0546)        # Table 5.4
    assert (typical['model'], typical['q_y']) == ('G_I', 0.14)
    assert subject_driver('1').name == 'novice.yaml'


def test_every_track_is_fitted_and_reported(small_study):
    out, result = small_study
    assert result.fits == 8 and result.errors == 0           # 4 tracks x 2 models x 1 delay
    store = ResultsStore(out / 'results.sqlite', readonly=True)
    try:
        rows = list(store.rows())
    finally:
        store.close()
    assert {r['model'] for r in rows} == {'G_I', 'G_II'}
    assert result.report.name == 'index.html' and result.report.exists()
    assert set(result.times_s) == {'drive', 'identify', 'report', 'total'}


def test_a_re_run_resumes_and_bad_options_are_refused(small_study, capsys):
    out, first = small_study
    again = run_study(out, subjects=['1', '2'], models=['G_I', 'G_II'], delays_s=(0.2,),
                      tracks_per_session=1, workers=1)
    assert again.bags == first.bags and again.fits == first.fits
    assert again.times_s['drive'] < first.times_s['drive']    # nothing driven again
    assert main(['study', '--subjects', '7', '--out', str(out)]) == 2
    assert 'Table 5.1 has 1-5' in capsys.readouterr().err
    with pytest.raises(SystemExit) as bad:
        main(['study', '--delays', 'x', '--out', str(out)])
    assert bad.value.code == 2 and 'cannot read delays' in capsys.readouterr().err
    assert main(['study', '--out', str(out), '--subjects', '1', '--tracks', '1',
                 '--models', 'G_II', '--delays', '0.2', '--json']) == 0
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert d['tracks'] == 2 and d['fits'] == 2
