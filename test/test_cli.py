# SPDX-License-Identifier: Apache-2.0
"""The driver-sim command line: JSON output, degrees only here, one-line errors, exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from driver_sim.cli import COMMANDS, main


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_gains_json_has_the_documented_keys(capsys):
    d = _json(capsys, ['gains', '--model', 'G_I', '--speed-mps', '20', '--q-y', '0.05',
                       '--q-theta', '5', '--json'])
    assert set(d['state_gains']) == {'k_v', 'k_omega'}
    assert 0 < d['state_gains']['k_omega'] < 0.8 and 0 < d['state_gains']['k_v'] < 0.06
    assert len(d['preview_gains']) == len(d['preview_times_s']) == 81
    assert d['preview_times_s'][-1] == pytest.approx(4.0)
    assert d['solver'] == 'structured' and d['closed_loop']['stable'] is True
    assert {'k_y', 'k_theta', 'relative'} <= set(d['driver_frame_residual'])


def test_gains_of_g_iv_and_g_vii_name_their_extra_states(capsys):
    d4 = _json(capsys, ['gains', '--model', 'G_IV', '--json'])
    assert list(d4['state_gains']) == ['k_delta_1', 'k_delta_2', 'k_delta_3', 'k_delta_4',
                                       'k_v', 'k_omega']
    d7 = _json(capsys, ['gains', '--model', 'G_VII', '--nms-damping', '0.45', '--json'])
    assert list(d7['state_gains']) == ['k_delta', 'k_delta_dot', 'k_v', 'k_omega']


def test_gains_reports_g_v_unstable_at_50_with_delay(capsys):
    d = _json(capsys, ['gains', '--model', 'G_V', '--speed-mps', '50', '--loop-delay-s',
                       '0.2', '--json'])
    assert d['closed_loop']['stable'] is False      # section 3.4.6


def test_simulate_summary_uses_unit_named_keys(capsys):
    d = _json(capsys, ['simulate', '--road', 'random', '--seed', '2', '--speed-mps', '20',
                       '--duration-s', '30', '--delay-s', '0.2', '--noise-deg', '10',
                       '--noise-colour', 'M', '--json'])
    for key in ('rms_steer_deg', 'p95_lateral_error_m', 'p95_heading_error_deg',
                'buzzer_time_s', 'rms_noise_deg'):
        assert isinstance(d[key], float)
    assert d['rms_noise_deg'] == pytest.approx(10.0)


def test_negative_speed_is_one_line_and_exit_2(capsys):
    assert main(['simulate', '--speed-mps', '-3']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['driver-sim simulate: error: --speed-mps must be > 0, got -3.0; the '
                   'virtual driver drives forwards at a fixed speed']


def test_unknown_road_file_is_reported(capsys, tmp_path):
    assert main(['simulate', '--road', 'file', '--road-file', str(tmp_path / 'x.csv')]) == 2
    assert 'does not exist' in capsys.readouterr().err


def test_road_command_writes_a_readable_file(capsys, tmp_path):
    out = tmp_path / 'c.road.csv'
    d = _json(capsys, ['road', '--road', 'curve_180', '--radius-m', '66', '--width-m', '2.4',
                       '--out', str(out), '--json'])
    assert d['name'] == 'curve_180' and out.exists()


def test_the_cli_module_runs_and_lists_every_command():
    r = subprocess.run([sys.executable, '-m', 'driver_sim.cli', '--help'],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and 'usage: driver-sim' in r.stdout
    assert all(command in r.stdout for command in COMMANDS)


@pytest.mark.parametrize('command', list(COMMANDS))
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as done:      # argparse exits 0 after printing help
        main([command, '--help'])
    assert done.value.code == 0 and 'usage: driver-sim' in capsys.readouterr().out


@pytest.fixture(scope='module')
def curve_bag(tmp_path_factory):
    """A fixed-speed 25 m/s drive of one 180-degree curve, as ``simulate --out`` bags it."""
    out = tmp_path_factory.mktemp('sc') / 'curve'
    assert main(['simulate', '--road', 'curve_180', '--radius-m', '94', '--width-m', '3.2',
                 '--straight-m', '300', '--speed-mps', '25', '--duration-s', '30',
                 '--delay-s', '0.2', '--out', str(out), '--json']) == 0
    return out


def test_speed_choice_reduces_a_bag_to_its_curves(capsys, curve_bag, tmp_path):
    capsys.readouterr()
    d = _json(capsys, ['speed-choice', str(curve_bag), '--json', '--plot',
                       str(tmp_path / 'figs')])
    (c,) = d['curves']
    assert c['radius_m'] == pytest.approx(94.0) and c['width_m'] == 3.2
    assert c['mean_speed_mps'] == pytest.approx(25.0)
    assert c['lateral_accel_mps2'] == pytest.approx(25.0 ** 2 / 94.0, rel=0.02)
    assert 0.2 < c['p95_lateral_error_m'] < 1.0      # G_I {0.05, 5} cuts the corner
    assert all(f == [] for f in d['fits'].values())       # one curve fits no model
    assert len(d['figures']) == 4 and all((tmp_path / 'figs').glob('*.png'))


def test_speed_choice_bad_input_is_one_line_and_exit_2(capsys, curve_bag, tmp_path):
    assert main(['speed-choice', str(curve_bag), '--models', 'taragin']) == 2
    assert "unknown speed-choice model(s) taragin; valid: surface" in capsys.readouterr().err
    rnd = tmp_path / 'rnd'
    assert main(['simulate', '--road', 'random', '--length-m', '900', '--duration-s', '20',
                 '--out', str(rnd)]) == 0
    capsys.readouterr()
    assert main(['speed-choice', str(rnd)]) == 2
    assert 'no constant-radius curves in the bags given' in capsys.readouterr().err
    assert main(['speed-choice', str(tmp_path / 'missing')]) == 2
    assert 'does not exist' in capsys.readouterr().err


def test_offline_free_speed_drive_round_trips_table_2_1(capsys, tmp_path):
    """No ROS: the virtual driver chooses its speeds on the 25-curve road (Table 2.1
    surface, Table 5.4 weights), the drive is bagged, and the chapter-2 analysis of the bag
    finds the surface again (r^2 > 0.99, coefficients within 30 %) and the T_LC of Table 2.8
    within 25 %; the bag is a free-speed trial (speed_mps 0) with its pedals."""
    from driver_sim.core.speed_models import TABLE_2_1
    from driver_sim.io.trial_data import load_trial

    bag = tmp_path / 'ch2'
    drivers = Path(__file__).resolve().parents[1] / 'params' / 'drivers'
    d = _json(capsys, ['simulate', '--driver', str(drivers / 'typical.yaml'), '--road',
                       'chapter2', '--seed', '2006', '--speed-choice',
                       str(drivers / 'speed_choice_table_2_1.yaml'), '--duration-s', '3000',
                       '--out', str(bag), '--json'])
    assert d['free_speed'] and 35.0 < d['speed_mps'] < 60.0
    data = load_trial(bag)
    assert data.metadata.speed_mps == 0.0
    assert data.stream('pedals')['time_s'].size == data.stream('steer_cmd')['time_s'].size
    out = _json(capsys, ['speed-choice', str(bag), '--models', 'surface,lct_width', '--json'])
    assert len(out['curves']) == 25
    (surface,) = out['fits']['surface']
    assert surface['r2'] > 0.99
    for name, value in TABLE_2_1.items():
        assert surface['coefficients'][name] == pytest.approx(value, rel=0.3), name
    table_2_8 = {262: 2.67, 190: 1.93, 129: 1.86, 94: 1.43, 66: 1.00}
    for fit in out['fits']['lct_width']:
        radius = round(float(fit['group'].split('=')[1]))
        assert fit['coefficients']['lct_s'] == pytest.approx(table_2_8[radius], rel=0.25)


def test_offline_path_error_drive_and_its_weights_recovered_by_speed_choice(capsys, tmp_path):
    """Issue 14, items 3 and 4, without ROS: the path-error driver (shipped file: W2 0.07,
    W3 160) drives the 25-curve course into a bag; `speed-choice --path-error-driver`
    recovers its weights within 20 % from the bag, and the chapter-2 analysis finds the
    time within the lane rising with width (Figure 2.27's subject: 55 % to 96 %)."""
    bag = tmp_path / 'ch2_path_error'
    params = Path(__file__).resolve().parents[1] / 'params'
    choice = params / 'drivers' / 'speed_choice_path_error.yaml'
    d = _json(capsys, ['simulate', '--driver', str(params / 'drivers' / 'typical.yaml'),
                       '--road', 'chapter2', '--seed', '2006', '--speed-choice', str(choice),
                       '--duration-s', '3000', '--out', str(bag), '--json'])
    assert d['free_speed']
    out = _json(capsys, ['speed-choice', str(bag), '--models', 'surface', '--json',
                         '--path-error-driver', str(params / 'drivers' / 'typical.yaml'),
                         '--path-error-choice', str(choice)])
    assert len(out['curves']) == 25
    w = out['path_error_weights']
    assert w['w_lateral_accel'] == pytest.approx(0.07, rel=0.2)
    assert w['w_time'] == pytest.approx(160.0, rel=0.2)
    lam = [out['risk_percentiles'][k] for k in sorted(out['risk_percentiles'], key=float)]
    assert lam[-1] > lam[0] + 20.0
    assert main(['speed-choice', str(bag), '--models', 'surface', '--path-error-driver',
                 str(params / 'drivers' / 'typical.yaml'), '--path-error-choice',
                 str(choice)]) == 0
    assert 'path-error hypothesis (section 2.3), W1 = 1 held' in capsys.readouterr().out
    # the 20 m/s weights alone lose stability above ~48 m/s: the speeds driven are named
    assert main(['speed-choice', str(bag), '--models', 'surface', '--path-error-driver',
                 str(params / 'drivers' / 'typical.yaml')]) == 2
    assert 'lie outside the candidate speeds' in capsys.readouterr().err


def test_version_names_the_package_and_its_git_revision(capsys):
    from driver_sim.provenance import git_revision

    with pytest.raises(SystemExit) as done:
        main(['--version'])
    out = capsys.readouterr().out
    assert done.value.code == 0 and out.startswith('driver_sim ') and git_revision() in out


def test_help_shows_the_defaults_it_does_not_already_state(capsys):
    with pytest.raises(SystemExit):
        main(['identify', '--help'])
    text = ' '.join(capsys.readouterr().out.split())       # argparse wraps the lines
    assert '(default: 2/2)' in text and '(default: results.sqlite)' in text
    assert '(default: None)' not in text and '(default: False)' not in text
    assert 'default G_I) (default' not in text             # said once, not twice


@pytest.mark.parametrize(('option', 'value', 'message'), [
    ('--noise-order', '3', "noise order '3' is not nc/na (e.g. 2/2, 4/4), aic, bic or white"),
    ('--noise-order', '2/x', "noise order '2/x' is not nc/na"),
    ('--delays', '0.1,abc', "cannot read delays '0.1,abc'"),
])
def test_a_bad_identify_option_is_refused_by_the_parser_before_any_job(
        tmp_path, capsys, option, value, message):
    """``--noise-order 3`` was once accepted: every job became an error row, exit 0."""
    store = tmp_path / 'r.sqlite'
    with pytest.raises(SystemExit) as done:
        main(['identify', str(tmp_path), option, value, '--store', str(store)])
    err = capsys.readouterr().err
    assert done.value.code == 2 and f'argument {option}: ' in err and message in err
    assert not store.exists()                                # nothing was written


def test_noise_orders_are_normalised_once_for_the_jobs_and_the_fit():
    from driver_sim.offline.batch import parse_noise_order

    assert [parse_noise_order(t) for t in ('2/2', ' 04/4 ', 'AIC', 'bic', 'white')] == [
        '2/2', '4/4', 'aic', 'bic', 'white']


def test_bag_info_gives_per_topic_counts_rates_qos_and_the_duration(capsys, tmp_path):
    assert main(['simulate', '--duration-s', '12', '--out', str(tmp_path / 'bag')]) == 0
    capsys.readouterr()
    assert main(['bag', 'info', str(tmp_path / 'bag'), '--json']) == 0
    info = json.loads(capsys.readouterr().out)
    state = info['topics']['/vehicle_state']
    assert state['messages'] == 240 and state['rate_hz'] == pytest.approx(20.0)
    assert state['qos'] == ['reliable/volatile/2000']          # simulated: every sample
    assert info['topics']['/road']['qos'] == ['reliable/transient_local/1']
    assert info['duration_s'] == pytest.approx(11.95) and info['start_s'] == 0.0
    assert main(['bag', 'info', str(tmp_path / 'bag')]) == 0
    text = capsys.readouterr().out
    assert 'over 11.950 s' in text and '/vehicle_state' in text and '20.0 Hz' in text


def test_validate_reports_its_progress_in_plain_lines_when_not_on_a_terminal(capsys):
    assert main(['validate', '--trials', '2', '--workers', '1', '--speed-mps', '20']) == 0
    err = capsys.readouterr().err
    assert 'validate: 1/2 trials (50 %)' in err and 'validate: 2/2 trials (100 %)' in err
    assert '\r' not in err


def test_validate_takes_the_noise_order_as_identify_does(capsys):
    assert main(['validate', '--trials', '2', '--workers', '1', '--noise-order', 'white',
                 '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['noise_order'] == 'white'
    with pytest.raises(SystemExit) as ex:
        main(['validate', '--noise-order', '3'])
    assert ex.value.code == 2
    assert "noise order '3' is not nc/na" in capsys.readouterr().err


def test_the_renamed_options_still_work_for_a_while_and_say_so(capsys, tmp_path):
    from driver_sim.io.results_store import ResultsStore
    assert main(['validate', '--trials', '2', '--workers', '1', '--noise-model', 'white',
                 '--json']) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)['noise_order'] == 'white' and 'deprecated' in out.err
    store = ResultsStore(tmp_path / 'r.sqlite')
    store.add([{'job_key': 'x', 'model': 'G_I', 'status': 'error', 'message': 'bad bag'}])
    store.close()
    assert main(['report', str(tmp_path / 'r.sqlite'), '--out', str(tmp_path / 'rep')]) == 0
    assert 'positional STORE is deprecated' in capsys.readouterr().err
    assert 'bad bag' in (tmp_path / 'rep' / 'index.html').read_text()


def test_experiment_run_refuses_a_bad_max_duration_before_any_node_starts(capsys):
    from driver_sim.cli import main as cli_main

    for bad in ('-1', '0', 'nan'):
        code = cli_main(['experiment', 'run', 'params/experiments/chapter2_speed_choice_virtual'
                         '.yaml', '--max-duration-s', bad])
        assert code == 2
        assert '--max-duration-s must be a number > 0' in capsys.readouterr().err
