# SPDX-License-Identifier: Apache-2.0
"""`ros2 run driver_sim <node>` and the runner find the nodes in both install layouts.

``ros2 run``'s lookup is emulated with ament_index_python as ros2run does it: the package's
prefix from the ament index, then an executable file of that name under
``<prefix>/lib/<package>``. The pip/venv layout is this environment (``make setup``); the
colcon layout is a prefix laid out as ``colcon build`` installs an ament_python package.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from driver_sim.errors import DriverSimError
from driver_sim.executables import NODES
from driver_sim.experiment import processes
from driver_sim.experiment.processes import executable, isolated_env

pytestmark = pytest.mark.ros


def _ros2_run_lookup(package: str, name: str, prefix_path: str) -> Path | None:
    """What ``ros2 run package name`` would execute with this AMENT_PREFIX_PATH."""
    for prefix in prefix_path.split(os.pathsep):
        marker = Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages'
        if (marker / package).is_file():
            for root, _dirs, files in os.walk(Path(prefix) / 'lib' / package):
                if name in files and os.access(Path(root) / name, os.X_OK):
                    return Path(root) / name
            return None                       # ros2run: the first prefix with the package
    return None


def _bogus_parameter_exit(path: Path, env: dict[str, str]) -> tuple[int, str]:
    """Run a node with an unknown parameter: it exits 2 naming it (the node's own check)."""
    out = subprocess.run([str(path), '--ros-args', '-p', 'no_such_key:=1'], env=env,
                         capture_output=True, text=True, timeout=60)
    return out.returncode, out.stdout + out.stderr


def test_pip_layout_every_node_is_where_ros2_run_looks_and_runs(domain_id, tmp_path):
    env = isolated_env(domain_id, tmp_path / 'ros')
    env['AMENT_PREFIX_PATH'] = sys.prefix
    for name in NODES:
        found = _ros2_run_lookup('driver_sim', name, env['AMENT_PREFIX_PATH'])
        assert found == Path(sys.prefix) / 'lib' / 'driver_sim' / name, name
    code, text = _bogus_parameter_exit(Path(sys.prefix) / 'lib' / 'driver_sim' / 'road_server',
                                       env)
    assert code == 2 and 'no_such_key' in text and "'road_server'" in text, text


def test_colcon_layout_the_runner_takes_the_ament_index_entry_point(domain_id, tmp_path,
                                                                    monkeypatch):
    prefix = tmp_path / 'install' / 'driver_sim'
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'driver_sim').touch()
    lib = prefix / 'lib' / 'driver_sim'
    lib.mkdir(parents=True)
    module, func = NODES['road_server'].split(':')
    script = lib / 'road_server'               # as setuptools writes an entry point
    script.write_text(f'#!{sys.executable}\nimport sys\nfrom {module} import {func}\n'
                      f'sys.exit({func}())\n')
    script.chmod(0o755)
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join([str(prefix), sys.prefix]))
    assert _ros2_run_lookup('driver_sim', 'road_server', os.environ['AMENT_PREFIX_PATH']) \
        == script
    assert executable('road_server') == str(script)
    assert processes.node_dirs()[0] == lib
    env = isolated_env(domain_id, tmp_path / 'ros')
    code, text = _bogus_parameter_exit(Path(executable('road_server')), env)
    assert code == 2 and 'no_such_key' in text, text
    # a node the colcon prefix lacks comes from the next place (this environment's scripts)
    assert Path(executable('recorder')).parent != lib


def test_a_missing_node_names_where_it_was_looked_for(monkeypatch, tmp_path):
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    with pytest.raises(DriverSimError, match=r"node executable 'no_such_node' not found in "
                                             r".*bin.*AMENT_PREFIX_PATH"):
        executable('no_such_node')
