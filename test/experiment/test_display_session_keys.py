# SPDX-License-Identifier: Apache-2.0
"""The display keys of a session (experiment.display_session): checked before any node."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from driver_sim.cli import main
from driver_sim.errors import ConfigError
from driver_sim.experiment.display_session import (
    DISPLAY_NODE,
    display_node_parameters,
    preflight,
)
from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session

REPO = Path(__file__).resolve().parents[2]
_HEAD = """\
session: keys
steering: human
clock_mode: realtime
vehicle: {vehicle}
road: {{kind: straight, length_m: 100.0}}
trials:
  - {{track: 1, speed_mps: 15.0, width_m: 3.5, warmup_s: 1.0}}
"""


def _session(tmp: Path, extra: str, steering: str = 'human') -> Path:
    p = tmp / 'session.yaml'
    text = _HEAD.format(vehicle=REPO / 'params' / 'vehicle.yaml').replace(
        'steering: human', f'steering: {steering}')
    p.write_text(text + textwrap.dedent(extra))
    return p


def test_pilot_desk_is_a_short_desk_session_in_a_window():
    s = load_session(REPO / 'params' / 'experiments' / 'pilot_desk.yaml')
    assert (s.steering, s.clock_mode) == ('human', 'realtime')
    assert (s.display.display, s.display.input, s.display.audio) == ('window', 'desk', 'on')
    assert 2 <= len(s.trials) <= 3 and all(t.duration_s < 30.0 for t in s.trials)
    nodes = ExperimentRunner(s, '/nonexistent').node_parameters()
    assert not {'can_bridge', 'wheel_emulator'} & set(nodes)     # desk: no CAN node
    assert nodes['vehicle_dynamics']['lockstep_ready_nodes'].split(',')[-1] == DISPLAY_NODE
    assert nodes['vehicle_dynamics']['publish_torque'] is False   # no motor to drive


def test_human_defaults_are_a_window_the_can_wheel_and_sound(tmp_path):
    s = load_session(_session(tmp_path, ''))
    assert (s.display.display, s.display.input, s.display.audio) == ('window', 'can', 'on')
    nodes = ExperimentRunner(s, tmp_path).node_parameters()
    assert 'can_bridge' in nodes and nodes[DISPLAY_NODE]['input'] == 'can'
    assert 'driver_display' in nodes['vehicle_dynamics']['lockstep_ready_nodes']
    assert load_session(_session(tmp_path, 'audio: off\n')).display.audio == 'none'


def test_no_display_no_sound_and_can_starts_no_display(tmp_path):
    s = load_session(_session(tmp_path, 'display: none\naudio: none\n'))
    assert display_node_parameters(s.display) == {}
    nodes = ExperimentRunner(s, tmp_path).node_parameters()
    assert DISPLAY_NODE not in nodes
    assert DISPLAY_NODE not in nodes['vehicle_dynamics']['lockstep_ready_nodes']


@pytest.mark.parametrize(('extra', 'message'), [
    ('display: screen\n', r'display must be one of window, offscreen, none, got .screen'),
    ('input: mouse\n', r'input must be one of can, desk, joystick, got .mouse'),
    ('audio: loud\n', r'audio must be one of on, none, got .loud'),
    ('display: none\ninput: desk\n', r'input: desk .* display is none'),
    ('display_params: nowhere.yaml\n', r'display_params file .*nowhere.yaml does not exist'),
])
def test_bad_display_keys_are_one_line_naming_the_key(tmp_path, extra, message):
    with pytest.raises(ConfigError, match=message) as err:
        load_session(_session(tmp_path, extra))
    assert '\n' not in str(err.value)


def test_display_keys_in_a_virtual_session_are_refused(tmp_path):
    with pytest.raises(ConfigError, match=r'input: for steering: human only'):
        load_session(_session(tmp_path, 'input: desk\n', steering='virtual'))


def test_display_params_files_are_checked_by_parameter_name(tmp_path):
    f = tmp_path / 'display.yaml'
    f.write_text('driver_display:\n  ros__parameters:\n    width_px: 800\n    desk.rate_hzz: 1\n')
    with pytest.raises(ConfigError, match=r"'driver_display': unknown key\(s\) "
                                          r'desk.rate_hzz; valid keys: .*desk.rate_hz'):
        load_session(_session(tmp_path, f'display_params: {f}\n'))
    f.write_text('driver_display:\n  ros__parameters:\n    input: desk\n')
    with pytest.raises(ConfigError, match=r'sets input; set it in the session file'):
        load_session(_session(tmp_path, f'display_params: {f}\n'))
    f.write_text('driver_display:\n  ros__parameters:\n    width_px: 800\n'
                 '    desk.rate_hz: 250.0\n')
    s = load_session(_session(tmp_path, f'display_params: {f}\ninput: desk\n'))
    assert s.display.params_file == str(f)


def test_cli_exits_2_on_a_bad_key_before_anything_runs(tmp_path, capsys):
    out = tmp_path / 'out'
    assert main(['experiment', 'run', str(_session(tmp_path, 'input: wheel\n')),
                 '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'input must be one of can, desk, joystick' in err
    assert not out.exists()


def test_window_without_a_display_exits_2_naming_display_and_its_options(
        tmp_path, monkeypatch, capsys):
    monkeypatch.delenv('DISPLAY', raising=False)
    s = _session(tmp_path, 'display: window\ninput: desk\n')
    with pytest.raises(ConfigError, match='display'):
        preflight(load_session(s).display)
    out = tmp_path / 'out'
    assert main(['experiment', 'run', str(s), '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert 'display is window' in err and 'DISPLAY is not set' in err
    assert 'display: offscreen' in err and 'display: none' in err
    assert not out.exists()          # refused before any node (or the run directory)
    preflight(load_session(_session(tmp_path, 'display: offscreen\n')).display)   # fine


def test_the_summary_says_when_the_display_could_not_keep_50_hz():
    from driver_sim.cli.experiment import _trial_line

    row = {'track': 1, 'speed_mps': 15.0, 'width_m': 3.5, 'mean_speed_mps': 15.0,
           'rms_steer_deg': 1.0, 'p95_lateral_error_m': 0.2, 'buzzer_time_s': 0.0,
           'wall_time_s': 9.0, 'bag': 'b', 'outcome': 'completed', 'abort_reason': '',
           'display': {'level': 1, 'message': 'display runs at 31.0 Hz, below 50 Hz',
                       'state_age_p95_ms': '41.5'}}
    line = _trial_line(row)
    assert 'display: WARNING display runs at 31.0 Hz, below 50 Hz' in line
    assert 'state age p95 41.5 ms' in line
    ok = _trial_line({**row, 'display': {'level': 0, 'message': '59.8 Hz',
                                         'state_age_p95_ms': '18.0'}})
    assert 'WARNING' not in ok and 'display: 59.8 Hz' in ok
    aborted = _trial_line({**row, 'outcome': 'aborted', 'abort_reason': 'the subject '
                           'pressed Esc (trial 0)', 'display': {}})
    assert 'ABORTED: the subject pressed Esc' in aborted and 'display' not in aborted
