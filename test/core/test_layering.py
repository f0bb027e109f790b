# SPDX-License-Identifier: Apache-2.0
"""The README's layer table, enforced: what each package of driver_sim may import.

Two checks, as STYLE R1 asks: every import statement of every module (also those inside
functions) is read with `ast` and held against the table; and each ROS-free package is
imported module by module in a fresh interpreter where ``sys.modules['rclpy'] = None`` (and
the message packages, and what else the package must not use), so that an import of them,
direct or through another module, raises. The offline ``driver-sim`` commands run in such
an interpreter too.
"""

from __future__ import annotations

import ast
import json
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import driver_sim
import driver_sim.core

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / 'driver_sim'

#: The README's layer table: room -> the rooms of driver_sim it may import, besides itself
#: and the CONTRACTS below (which every room may import). Top-level modules are rooms too.
LAYERS: dict[str, frozenset[str]] = {
    'core': frozenset(),
    'identification': frozenset({'core'}),
    'sim': frozenset({'core', 'io'}),
    'can': frozenset({'core'}),
    'io': frozenset({'core'}),
    'analysis': frozenset({'core', 'identification', 'io'}),
    'offline': frozenset({'analysis', 'core', 'identification', 'io', 'plotting',
                          'provenance'}),
    'display': frozenset({'core'}),
    'online': frozenset({'analysis', 'core', 'identification', 'io', 'offline'}),
    'nodes': frozenset({'can', 'core', 'display', 'io', 'online', 'sim'}),
    'experiment': frozenset({'can', 'core', 'display', 'io', 'nodes', 'online', 'provenance'}),
    'cli': frozenset({'analysis', 'can', 'core', 'display', 'experiment', 'identification',
                      'io', 'offline', 'online', 'plotting', 'provenance', 'sim', 'study'}),
    'study': frozenset({'core', 'experiment', 'io', 'offline'}),
    'plotting': frozenset({'core'}),
    'provenance': frozenset(),
    'trial_info': frozenset(),
    'topics': frozenset(),
    'executables': frozenset(),
    'errors': frozenset(),
}

#: ROS client library and every message package the graph uses.
ROS = ('rclpy', 'driver_sim_msgs', 'std_msgs', 'builtin_interfaces', 'geometry_msgs',
       'nav_msgs', 'visualization_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'rcl_interfaces',
       'rosidl_runtime_py')
#: Third-party packages a room must not import, beyond ROS (README: "depends on").
NUMERICS_ONLY = ('rosbags', 'mcap', 'yaml', 'matplotlib', 'can', 'cantools', 'dask')
FORBIDDEN: dict[str, tuple[str, ...]] = {
    'core': ROS + NUMERICS_ONLY,
    'identification': ROS + NUMERICS_ONLY,
    'sim': ROS + ('matplotlib', 'can', 'cantools', 'dask'),
    'can': ROS + ('rosbags', 'mcap', 'matplotlib', 'dask'),
    'io': ROS + ('matplotlib', 'can', 'cantools', 'dask'),
    'analysis': ROS + ('matplotlib', 'can', 'cantools', 'dask'),
    'offline': ROS + ('can', 'cantools'),
    'online': ROS + ('can', 'cantools'),
    'plotting': ROS + ('rosbags', 'mcap', 'yaml', 'can', 'cantools', 'dask'),
    'display': ROS + NUMERICS_ONLY,
    'provenance': ROS + NUMERICS_ONLY,
    'errors': ROS + NUMERICS_ONLY,
    'trial_info': ROS + NUMERICS_ONLY,
    'topics': ROS + NUMERICS_ONLY,
    'executables': ROS + NUMERICS_ONLY,
    'cli': ROS,
}
#: The only modules outside nodes/ that talk ROS: the experiment runner (rclpy, started
#: lazily in `ExperimentRunner.run`) and its own node (rclpy and the messages).
ROS_OUTSIDE_NODES = {'driver_sim.experiment.runner': {'rclpy'},
                     'driver_sim.experiment.runner_node': set(ROS),
                     'driver_sim.experiment.watch_node': set(ROS)}
#: ``driver-sim`` commands that start the ROS graph; every other command is offline.
ROS_COMMANDS = {'driver_sim.cli.experiment', 'driver_sim.cli.demo', 'driver_sim.cli.watch'}
#: README: nodes/convert.py is the only module importing both the messages and core.
#: These node files still do (they build their core objects from core directly); the list
#: must shrink, never grow: the test fails if one listed here no longer does.
MSGS_AND_CORE_STILL = {'driver_sim.nodes.lateral_error_node',
                       'driver_sim.nodes.virtual_driver_node'}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def _room(module: str) -> str:
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else ''


def _imports() -> dict[str, set[str]]:
    """module -> every absolute module name its import statements name (any depth)."""
    out: dict[str, set[str]] = {}
    for path in sorted(PACKAGE.rglob('*.py')):
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0, f'{path}: relative import; write driver_sim.<room>'
                assert node.module is not None
                names.add(node.module)
                if node.module == 'driver_sim':       # from driver_sim import plotting
                    names.update(f'driver_sim.{a.name}' for a in node.names)
        out[_module_name(path)] = names
    return out


IMPORTS = _imports()

#: Rooms every room may import: the error tree, the trial contract and the topic table
#: (plain data with no imports of their own beyond errors).
CONTRACTS = frozenset({'errors', 'trial_info', 'topics'})


def test_every_room_of_the_package_is_in_the_layer_table():
    rooms = {_room(m) for m in IMPORTS} - {''}
    assert rooms == set(LAYERS), ('add the new room to LAYERS and the README layer table: '
                                  f'{sorted(rooms ^ set(LAYERS))}')


@pytest.mark.parametrize('room', sorted(LAYERS))
def test_each_room_imports_only_the_rooms_the_table_allows(room):
    allowed = LAYERS[room] | {room} | CONTRACTS
    bad = {f'{m} imports {n}' for m, names in IMPORTS.items() if _room(m) == room
           for n in names if n.split('.')[0] == 'driver_sim' and n != 'driver_sim'
           and _room(n) not in allowed}
    assert not bad, sorted(bad)


@pytest.mark.parametrize('room', sorted(FORBIDDEN))
def test_no_module_of_a_room_names_a_package_it_must_not_use(room):
    bad = {f'{m} imports {n}' for m, names in IMPORTS.items() if _room(m) == room
           for n in names if n.split('.')[0] in FORBIDDEN[room]}
    assert not bad, sorted(bad)


def test_only_nodes_and_the_experiment_runner_import_ros():
    talks_ros = {m for m, names in IMPORTS.items()
                 if any(n.split('.')[0] in ROS for n in names)}
    outside = {m for m in talks_ros if _room(m) != 'nodes'}
    assert outside == set(ROS_OUTSIDE_NODES), sorted(outside ^ set(ROS_OUTSIDE_NODES))
    for m, may in ROS_OUTSIDE_NODES.items():
        used = {n.split('.')[0] for n in IMPORTS[m]} & set(ROS)
        assert used <= may, f'{m} imports {sorted(used - may)}'


def test_only_convert_imports_both_messages_and_core():
    both = {m for m, names in IMPORTS.items()
            if any(n.split('.')[0] == 'driver_sim_msgs' for n in names)
            and any(_room(n) == 'core' for n in names if n.startswith('driver_sim.'))}
    assert both - MSGS_AND_CORE_STILL == {'driver_sim.nodes.convert'}
    assert both >= MSGS_AND_CORE_STILL, ('no longer imports both: remove from '
                                         f'MSGS_AND_CORE_STILL: {MSGS_AND_CORE_STILL - both}')


def test_offline_commands_never_reach_the_ros_runner():
    ros_side = ('driver_sim.experiment.runner', 'driver_sim.experiment.runner_node',
                'driver_sim.nodes')
    for m, names in IMPORTS.items():
        if _room(m) == 'cli' and m not in ROS_COMMANDS:
            assert not {n for n in names if n.startswith(ros_side)}, m


def test_the_runner_node_does_not_import_the_runner_that_starts_it():
    """runner imports runner_node (in run()); the reverse would be an import cycle."""
    assert 'driver_sim.experiment.runner' not in IMPORTS['driver_sim.experiment.runner_node']


#: Installed first on sys.meta_path: an import of a blocked name (or below it) is recorded
#: and raises ImportError, so neither a direct nor a transitive import of it can succeed,
#: and one that a module catches and works around is still seen.
_BLOCKER = """
import importlib, json, sys
BLOCKED = {blocked!r}
TRIED = []
class _Blocker:
    def find_spec(self, name, path=None, target=None):
        if any(name == b or name.startswith(b + '.') for b in BLOCKED):
            TRIED.append(name)
            raise ImportError(f'{{name}} is blocked in this layering test')
        return None
sys.meta_path.insert(0, _Blocker())
"""

_PROBE = _BLOCKER + """
for name in {modules!r}:
    importlib.import_module(name)
print(json.dumps({{'loaded': sorted(k for k, v in sys.modules.items() if v is not None),
                  'tried': sorted(set(TRIED))}}))
"""


def _env() -> dict[str, str]:
    return {**os.environ, 'PYTHONPATH': os.pathsep.join(
        [str(REPO), *filter(None, [os.environ.get('PYTHONPATH')])])}


def _probe(modules: list[str], blocked: tuple[str, ...]) -> set[str]:
    """Import `modules` in a fresh interpreter with `blocked` blocked; what got loaded."""
    code = _PROBE.format(blocked=blocked, modules=modules)
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         env=_env(), cwd=REPO, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result['tried'] == [], f'tried to import {result["tried"]}'
    return set(result['loaded'])


def _modules_of(room: str) -> list[str]:
    """Every module of a room; of experiment, all but its rclpy nodes (the runner's own
    and the watcher's)."""
    return sorted(m for m in IMPORTS if _room(m) == room and m not in (
        'driver_sim.experiment.runner_node', 'driver_sim.experiment.watch_node'))


def _core_modules() -> list[str]:
    return sorted(f'driver_sim.core.{m.name}'
                  for m in pkgutil.iter_modules(driver_sim.core.__path__))


def test_core_has_the_expected_modules():
    names = {m.rsplit('.', 1)[1] for m in _core_modules()}
    assert {'vehicle_model', 'road', 'lateral_error', 'lqr_preview', 'lqr_driver',
            'closed_loop', 'stability', 'speed_curves', 'speed_models', 'path_error'} <= names


def _reach(room: str) -> set[str]:
    """The rooms `room` may reach through the table, itself and errors included."""
    seen, todo = {room} | CONTRACTS, [room]
    while todo:
        for r in LAYERS[todo.pop()] - seen:
            seen.add(r)
            todo.append(r)
    return seen


@pytest.mark.parametrize('room', sorted(set(FORBIDDEN) - {'cli'}) + ['experiment'])
def test_each_ros_free_room_imports_with_ros_and_its_forbidden_packages_blocked(room):
    """Each module in a fresh interpreter with rclpy, the messages, ... blocked, and the
    rooms the table does not let it reach."""
    modules = _modules_of(room)
    assert modules
    reach = _reach(room)
    own_blocked = tuple(f'driver_sim.{r}' for r in sorted(set(LAYERS) - reach))
    loaded = _probe(modules, FORBIDDEN.get(room, ROS) + own_blocked)
    assert set(modules) <= loaded
    own = {_room(m) for m in loaded if m.split('.')[0] == 'driver_sim'} - {''}
    assert own <= reach, own - reach


_OFFLINE_SESSION = _BLOCKER + """
from driver_sim.cli import main
out = sys.argv[1]
for argv in (
        ['gains', '--model', 'G_I', '--json'],
        ['road', '--road', 'curve_180', '--out', out + '/road.yaml', '--json'],
        ['simulate', '--road', 'curve_180', '--speed-mps', '20', '--duration-s', '30',
         '--out', out + '/bag', '--json'],
        ['bag', 'info', out + '/bag'],
        ['speed-choice', out + '/bag', '--json'],
        ['identify', out + '/bag', '--models', 'G_I', '--delay-s', '0.2', '--store',
         out + '/results.sqlite', '--workers', '1', '--json'],
        ['results', 'show', '--store', out + '/results.sqlite'],
        ['replay', out + '/bag', '--frames', out + '/frames', '--end-s', '0.1', '--width',
         '160', '--height', '90', '--json']):
    code = main(argv)
    assert code == 0, (argv, code)
print(json.dumps(sorted(set(TRIED))))
"""


def test_offline_commands_run_with_rclpy_and_the_messages_blocked(tmp_path):
    """gains, road, simulate, bag, speed-choice, identify, results, replay: none needs
    ROS."""
    code = _OFFLINE_SESSION.format(blocked=ROS)
    out = subprocess.run([sys.executable, '-c', code, str(tmp_path)], capture_output=True,
                         text=True, env=_env(), cwd=REPO, timeout=600, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
    assert (tmp_path / 'results.sqlite').exists()
    assert len(list((tmp_path / 'frames').glob('frame_*.png'))) == 4     # 0.1 s at 30 fps
