# SPDX-License-Identifier: Apache-2.0
"""launch/driver_sim.launch.py, run against stand-ins of the launch packages.

The launch packages (launch, launch_ros) are not on the package index, so the file is
executed with small stand-ins of the four names it uses; the test checks what it declares
and the nodes it would start. test/nodes/test_standalone_graph.py drives that graph.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

import pytest

from driver_sim.errors import ConfigError
from driver_sim.executables import NODES
from driver_sim.experiment.standalone import LAUNCH_ARGUMENTS

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'launch' / 'driver_sim.launch.py'


class _Recorded:
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class _Configuration:
    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: dict[str, str]) -> str:
        return context[self.name]


def _stand_ins(share: Path) -> dict[str, types.ModuleType]:
    mods = {n: types.ModuleType(n) for n in (
        'launch', 'launch.actions', 'launch.substitutions', 'launch_ros', 'launch_ros.actions',
        'ament_index_python', 'ament_index_python.packages')}
    mods['launch'].LaunchDescription = lambda actions: list(actions)
    mods['launch.actions'].DeclareLaunchArgument = type('DeclareLaunchArgument', (_Recorded,), {})
    mods['launch.actions'].OpaqueFunction = type('OpaqueFunction', (_Recorded,), {})
    mods['launch.substitutions'].LaunchConfiguration = _Configuration
    mods['launch_ros.actions'].Node = type('Node', (_Recorded,), {})
    mods['ament_index_python.packages'].get_package_share_directory = \
        lambda pkg: str(share) if pkg == 'driver_sim' else pytest.fail(pkg)
    return mods


def _load(monkeypatch: pytest.MonkeyPatch, share: Path) -> types.ModuleType:
    for name, mod in _stand_ins(share).items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location('driver_sim_launch', LAUNCH)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _launch(monkeypatch: pytest.MonkeyPatch, **values: str) -> tuple[list, list]:
    module = _load(monkeypatch, ROOT)          # the source tree stands for the share dir
    actions = module.generate_launch_description()
    declared = [a for a in actions if type(a).__name__ == 'DeclareLaunchArgument']
    (opaque,) = [a for a in actions if type(a).__name__ == 'OpaqueFunction']
    context = {name: d.kwargs['default_value'] for d in declared for name in d.args}
    context.update(values)
    return declared, opaque.kwargs['function'](context)


def test_the_launch_file_imports_only_launch_ament_and_driver_sim():
    tree = ast.parse(LAUNCH.read_text())
    tops = {(n.module or '').split('.')[0] for n in ast.walk(tree)
            if isinstance(n, ast.ImportFrom)} | {a.name.split('.')[0] for n in ast.walk(tree)
                                                  if isinstance(n, ast.Import)
                                                  for a in n.names}
    assert tops == {'pathlib', 'ament_index_python', 'launch', 'launch_ros', 'driver_sim'}


def test_it_declares_every_argument_with_its_default_and_choices(monkeypatch, tmp_path):
    declared, _ = _launch(monkeypatch, out_dir=str(tmp_path))
    got = {d.args[0]: (d.kwargs['default_value'], tuple(d.kwargs['choices'] or ()))
           for d in declared}
    assert got == {k: (v[0], v[1]) for k, v in LAUNCH_ARGUMENTS.items()}
    assert {'steering', 'clock', 'driver', 'road', 'record'} <= set(got)
    assert got['steering'][1] == ('', 'human', 'virtual')


def test_by_default_it_starts_the_demo_graph_with_the_runner_s_command_lines(monkeypatch,
                                                                          tmp_path):
    _, nodes = _launch(monkeypatch, out_dir=str(tmp_path))
    exes = [n.kwargs['executable'] for n in nodes]
    assert exes == ['road_server', 'vehicle_dynamics', 'lateral_error_monitor', 'recorder',
                    'virtual_driver']
    assert set(exes) <= set(NODES)
    for n in nodes:
        assert n.kwargs['package'] == 'driver_sim'
        args = n.kwargs['ros_arguments']
        files = [args[i + 1] for i, a in enumerate(args) if a == '--params-file']
        assert files and all(Path(f).is_file() for f in files), args
    own = tmp_path / 'demo' / 'params' / 'vehicle_dynamics.yaml'
    assert str(own) in nodes[1].kwargs['ros_arguments']
    text = own.read_text()
    assert 'auto_start: true' in text and 'clock_mode: accelerated' in text


def test_record_false_drops_the_recorder_and_a_bad_value_is_named(monkeypatch, tmp_path):
    _, nodes = _launch(monkeypatch, out_dir=str(tmp_path), record='false',
                       clock='accelerated')
    assert 'recorder' not in [n.kwargs['executable'] for n in nodes]
    vehicle = (tmp_path / 'demo' / 'params' / 'vehicle_dynamics.yaml').read_text()
    assert 'lockstep_step_nodes: lateral_error_monitor\n' in vehicle   # not the recorder
    with pytest.raises(ConfigError, match=r"record:='maybe': use true or false"):
        _launch(monkeypatch, out_dir=str(tmp_path), record='maybe')
    with pytest.raises(ConfigError, match=r"steering:='wheel': use one of human, virtual"):
        _launch(monkeypatch, out_dir=str(tmp_path), steering='wheel')


def test_human_steering_on_a_desk_session_starts_the_display_not_the_virtual_driver(
        monkeypatch, tmp_path):
    _, nodes = _launch(monkeypatch, out_dir=str(tmp_path),
                       session=str(ROOT / 'params' / 'experiments' / 'pilot_desk.yaml'),
                       clock='realtime', road='curve_180')
    exes = [n.kwargs['executable'] for n in nodes]
    assert 'driver_display' in exes and 'virtual_driver' not in exes
    road = (tmp_path / 'pilot_desk' / 'params' / 'road_server.yaml').read_text()
    assert 'kind: curve_180' in road and 'publish_on_start: true' in road
