# SPDX-License-Identifier: Apache-2.0
"""STYLE R1: driver_sim.core imports numpy/scipy/statsmodels only, never ROS or file I/O layers."""

from __future__ import annotations

import json
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import driver_sim.core

REPO = Path(__file__).resolve().parents[2]

#: Modules that core must not import; set to None in sys.modules, so importing them raises.
FORBIDDEN = ('rclpy', 'driver_sim_msgs', 'rosbags', 'yaml', 'matplotlib', 'driver_sim.io',
             'driver_sim.nodes', 'driver_sim.cli')

_PROBE = """
import importlib, json, sys
for name in {forbidden!r}:
    sys.modules[name] = None
for name in {modules!r}:
    importlib.import_module(name)
print(json.dumps(sorted(k for k, v in sys.modules.items() if v is not None)))
"""


def _core_modules() -> list[str]:
    return sorted(f'driver_sim.core.{m.name}'
                  for m in pkgutil.iter_modules(driver_sim.core.__path__))


def test_core_has_the_expected_modules():
    names = {m.rsplit('.', 1)[1] for m in _core_modules()}
    assert {'vehicle_model', 'road', 'lateral_error', 'lqr_preview', 'lqr_driver',
            'closed_loop', 'stability'} <= names


def test_every_core_module_imports_without_ros_or_io():
    """Each module in a fresh interpreter with rclpy, driver_sim_msgs, ... blocked."""
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(
        [str(REPO), *filter(None, [os.environ.get('PYTHONPATH')])])}
    modules = _core_modules()
    code = _PROBE.format(forbidden=FORBIDDEN, modules=modules)
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         env=env, cwd=REPO, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert set(modules) <= loaded
    allowed_own = {'driver_sim', 'driver_sim.errors', 'driver_sim.core'}
    own = {m for m in loaded if m.split('.')[0] == 'driver_sim'}
    assert own <= allowed_own | set(modules), own - allowed_own - set(modules)
    assert not {m for m in loaded if m.split('.')[0] in ('rclpy', 'rosbags', 'yaml')}
