# SPDX-License-Identifier: Apache-2.0
"""package.xml names every runtime dependency driver_sim imports, by its rosdep key.

The keys below were read from ros/rosdistro ``rosdep/python.yaml`` (commit of 2026-08-22);
a distribution without a key there is listed in package.xml's pip-only comment and pinned in
requirements/core.txt instead.
"""

from __future__ import annotations

import ast
import functools
import importlib.metadata
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: PyPI distribution -> rosdep key (rosdep/python.yaml: ubuntu apt or pip entries).
ROSDEP_KEYS = {
    'numpy': 'python3-numpy',            # ubuntu: python3-numpy
    'scipy': 'python3-scipy',            # ubuntu: python3-scipy
    'PyYAML': 'python3-yaml',            # ubuntu: python3-yaml
    'python-can': 'python3-can',         # ubuntu: python3-can
    'cantools': 'python3-cantools-pip',  # pip: cantools
    'rosbags': 'python3-rosbags-pip',    # pip: rosbags
    'matplotlib': 'python3-matplotlib',  # ubuntu: python3-matplotlib
    'pygame': 'python3-pygame',          # ubuntu: python3-pygame
}


#: ROS packages the launch file imports that the PyPI wheels do not provide.
LAUNCH_ONLY = ('launch', 'launch_ros')


def _manifest() -> tuple[set[str], set[str], list[str]]:
    root = ET.parse(ROOT / 'package.xml').getroot()
    execs = {e.text.strip() for e in root.iter('exec_depend') if e.text}
    text = (ROOT / 'package.xml').read_text()
    m = re.search(r'<!-- pip-only: ([^\n]+)', text)
    assert m, 'package.xml has no "pip-only:" comment'
    pip_only = m.group(1).split()
    return execs, set(pip_only), pip_only


@functools.cache
def _third_party_imports() -> dict[str, str]:
    """Top-level module -> one file importing it, over every module of driver_sim."""
    found: dict[str, str] = {}
    for path in sorted([*(ROOT / 'driver_sim').rglob('*.py'), *(ROOT / 'launch').glob('*.py')]):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names and top not in ('driver_sim',
                                                                     '__future__'):
                    found.setdefault(top, str(path.relative_to(ROOT)))
    return found


@functools.cache
def _distributions() -> dict[str, list[str]]:
    return dict(importlib.metadata.packages_distributions())


def _distribution(module: str) -> str:
    dists = _distributions().get(module)
    assert dists, f'{module} is imported but installed by no distribution'
    return dists[0]


def test_every_imported_package_has_its_rosdep_key_or_is_listed_pip_only():
    execs, pip_only, _ = _manifest()
    missing = []
    for module, where in _third_party_imports().items():
        dists = _distributions().get(module, [])
        if any(d.startswith('ros-') for d in dists) or module.endswith('_msgs') or \
                module in LAUNCH_ONLY:
            key = module                          # a ROS package: its own name
        else:
            dist = _distribution(module)
            key = ROSDEP_KEYS.get(dist, '')
            if not key:
                if dist.lower() not in pip_only:
                    missing.append(f'{module} ({dist}, {where}): no rosdep key known; add '
                                   'it to ROSDEP_KEYS or to the pip-only comment')
                continue
        if key not in execs:
            missing.append(f'{module} ({where}): <exec_depend>{key}</exec_depend>')
    assert not missing, 'package.xml lacks:\n' + '\n'.join(missing)


def test_no_stale_python_keys_and_the_pip_only_ones_are_pinned():
    execs, _, pip_only = _manifest()
    used = {_distribution(m) for m in _third_party_imports() if m not in LAUNCH_ONLY}
    for dist, key in ROSDEP_KEYS.items():
        assert (key in execs) == (dist in used), f'{key}: declared {key in execs}, used ' \
                                                 f'{dist in used}'
    pinned = {re.split(r'[\[=<>]', line)[0].strip().lower()
              for line in (ROOT / 'requirements' / 'core.txt').read_text().splitlines()
              if line.strip() and not line.startswith('#')}
    assert set(pip_only) <= pinned, set(pip_only) - pinned


def test_ament_index_lookup_is_declared_and_the_test_keys_too():
    execs, _, _ = _manifest()
    assert 'ament_index_python' in execs            # experiment.processes finds the nodes
    assert {'launch', 'launch_ros'} <= execs         # the launch file's
    root = ET.parse(ROOT / 'package.xml').getroot()
    tests = {e.text for e in root.iter('test_depend')}
    assert {'python3-pytest', 'python3-pytest-timeout'} <= tests
