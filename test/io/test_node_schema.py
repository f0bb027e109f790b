# SPDX-License-Identifier: Apache-2.0
"""Strict parameter files: unknown sections and keys refused by the one loader (issue 10)."""

from __future__ import annotations

from pathlib import Path

import pytest

from driver_sim.cli import main
from driver_sim.errors import ConfigError
from driver_sim.io.node_schema import NODE_SCHEMAS, ROS_BUILTINS
from driver_sim.io.params_file import load_params, params_for

PARAMS = Path(__file__).resolve().parents[2] / 'params'
TYPICAL = (PARAMS / 'drivers' / 'typical.yaml').read_text()


def _file(tmp_path: Path, text: str, name: str = 'driver.yaml') -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize('path', sorted(
    p for p in PARAMS.rglob('*.yaml') if 'ros__parameters' in p.read_text()),
    ids=lambda p: p.name)
def test_every_shipped_parameter_file_passes_the_strict_loader(path):
    assert load_params(path)


def test_a_misspelled_node_section_is_refused_listing_the_nodes(tmp_path):
    bad = _file(tmp_path, TYPICAL.replace('virtual_driver:', 'virtual_drivr:'))
    with pytest.raises(ConfigError, match="section 'virtual_drivr' names no node") as err:
        params_for(bad)            # what simulate --driver reads: it took the only section
    assert 'virtual_driver' in str(err.value) and 'recorder' in str(err.value)


def test_an_unknown_key_is_refused_listing_the_valid_ones(tmp_path):
    bad = _file(tmp_path, TYPICAL.replace('q_theta: 19.4', 'q_thetaa: 19.4'))
    with pytest.raises(ConfigError, match='unknown key.*q_thetaa') as err:
        load_params(bad)
    assert 'q_theta,' in str(err.value) and str(bad) in str(err.value)


def test_a_nested_unknown_speed_choice_key_is_refused(tmp_path):
    text = (PARAMS / 'drivers' / 'speed_choice_table_2_1.yaml').read_text()
    bad = _file(tmp_path, text.replace('decel_mps2:', 'decel_mps:'))
    with pytest.raises(ConfigError, match=r'speed_choice\.decel_mps\b'):
        load_params(bad)


def test_a_wildcard_key_must_be_some_nodes_parameter(tmp_path):
    text = (PARAMS / 'vehicle.yaml').read_text()
    bad = _file(tmp_path, text.replace('mass_kg:', 'mass_kgg:'), 'vehicle.yaml')
    every = r"section '/\*\*' \(every node\): key\(s\) mass_kgg"
    with pytest.raises(ConfigError, match=every):
        load_params(bad)


def test_what_nodes_declare_besides_their_groups_is_accepted(tmp_path):
    ok = _file(tmp_path, """vehicle_dynamics:
  ros__parameters: {lockstep_graph: 'a,b', await_wheel: false, use_sim_time: true,
                    run_id: abc}
recorder:
  ros__parameters: {out_dir: x, flush_period_s: 0.5, auto_trial: false}
road_server:
  ros__parameters: {publish_on_start: false, vehicle_width_m: 2.0}
""")
    assert set(load_params(ok)) == {'vehicle_dynamics', 'recorder', 'road_server'}


def test_every_node_accepts_ros_own_parameters():
    for schema in NODE_SCHEMAS.values():
        assert set(ROS_BUILTINS) <= schema.names


def test_simulate_with_a_misspelled_key_exits_2_in_one_line(tmp_path, capsys):
    bad = _file(tmp_path, TYPICAL.replace('q_theta: 19.4', 'q_thetaa: 19.4'))
    assert main(['simulate', '--driver', str(bad), '--duration-s', '5']) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'q_thetaa' in err and 'valid keys' in err


@pytest.mark.parametrize('change', [('virtual_driver:', 'virtual_drivr:'),
                                    ('q_theta: 19.4', 'q_thetaa: 19.4')])
def test_experiment_with_a_bad_driver_file_exits_2_before_any_node(tmp_path, capsys, change):
    bad = _file(tmp_path, TYPICAL.replace(*change))
    out = tmp_path / 'out'
    code = main(['experiment', 'run', str(PARAMS / 'experiments' / 'demo.yaml'), '--driver',
                 str(bad), '--out', str(out), '--trials', '1'])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and change[1].rstrip(': 19.4') in err
    assert not out.exists()          # nothing started, nothing written
