# SPDX-License-Identifier: Apache-2.0
"""The ``can:`` section of a session and what the runner starts for it (no ROS)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from driver_sim.errors import ConfigError
from driver_sim.experiment.can_session import can_node_parameters, can_processes, can_section
from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / 'params' / 'experiments' / 'demo_hardware_path.yaml'


def _session(tmp: Path, can: str, steering: str = 'human') -> Path:
    path = tmp / 'session.yaml'
    path.write_text(textwrap.dedent(f"""\
        session: s
        steering: {steering}
        clock_mode: realtime
        driver: {REPO / 'params' / 'drivers' / 'typical.yaml'}
        vehicle: {REPO / 'params' / 'vehicle.yaml'}
        trials: [{{track: 1, speed_mps: 20.0, width_m: 3.5, road: {{seed: 1}}}}]
        """) + can)
    return path


def test_demo_session_runs_the_emulated_wheel_with_the_virtual_driver_as_hands(tmp_path):
    s = load_session(DEMO)
    assert s.steering == 'human' and s.clock_mode == 'realtime'
    assert s.can.emulator and s.can.hand == 'track'
    assert Path(s.can.mapping_file).is_absolute() and Path(s.can.mapping_file).exists()
    runner = ExperimentRunner(s, tmp_path)
    params = runner.node_parameters()
    assert params['vehicle_dynamics']['steer_source'] == 'human'
    assert params['vehicle_dynamics']['publish_torque'] is True
    assert params['can_bridge']['interface'] == 'virtual'
    assert params['wheel_emulator']['hand_mode'] == 'track'
    files = {name: tmp_path / f'{name}.yaml' for name in params}
    starts = dict(can_processes(s.can, files, vehicle=s.vehicle, driver=s.driver))
    assert set(starts) == {'can_bridge_emulated', 'virtual_driver'}
    assert starts['virtual_driver'][-2:] == ['-r', 'steer_cmd:=hand_target']
    assert s.driver in starts['virtual_driver']
    assert 'can_bridge' not in files and 'wheel_emulator' not in files   # taken by the hook


def test_a_human_session_without_a_can_section_runs_the_bridge_on_can0(tmp_path):
    s = load_session(_session(tmp_path, ''))
    params = ExperimentRunner(s, tmp_path).node_parameters()
    assert params['can_bridge']['interface'] == 'socketcan'
    assert params['can_bridge']['channel'] == 'can0'
    assert 'wheel_emulator' not in params and 'virtual_driver' not in params
    files = {n: tmp_path / f'{n}.yaml' for n in params}
    assert can_processes(s.can, files, vehicle=s.vehicle, driver=s.driver) == [
        ('can_bridge', ['--params-file', str(tmp_path / 'can_bridge.yaml')])]


def test_can_section_passes_bridge_and_wheel_parameters_through(tmp_path):
    s = load_session(_session(tmp_path, textwrap.dedent("""\
        can:
          interface: pcan
          channel: PCAN_USBBUS1
          bitrate: 1000000
          bridge: {max_torque_nm: 8.0}
        """)))
    p = can_node_parameters(s.can)['can_bridge']
    assert (p['interface'], p['channel'], p['bitrate'], p['max_torque_nm']) == (
        'pcan', 'PCAN_USBBUS1', 1000000, 8.0)


def test_virtual_steering_ignores_the_can_section(tmp_path):
    s = load_session(_session(tmp_path, 'can: {emulator: true}\n'))
    params = ExperimentRunner(s.replace(steering='virtual'), tmp_path).node_parameters()
    assert 'can_bridge' not in params and 'wheel_emulator' not in params


@pytest.mark.parametrize(('doc', 'match'), [
    ({'bus': 'can0'}, r'unknown key\(s\) bus; valid: mapping_file'),
    ({'hand': 'feet'}, 'can.hand must be one of none, torque, angle, track'),
    ({'emulator': 'yes'}, 'can.emulator must be true or false'),
    ({'bridge': 3}, 'can.bridge must be a mapping'),
    ({'bitrate': 'fast'}, 'can:'),
])
def test_bad_can_sections_are_refused(doc, match):
    with pytest.raises(ConfigError, match=match):
        can_section(doc, source='session.yaml')
