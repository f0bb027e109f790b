# SPDX-License-Identifier: Apache-2.0
"""ament_python package: `pip install .` (no ROS needed) or `colcon build`."""

import runpy
import shutil
import sys
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

PACKAGE = 'driver_sim'

# the node executables: one table, read without importing the package
NODES = runpy.run_path(str(Path(__file__).parent / PACKAGE / 'executables.py'))['NODES']


class BuildWithInterfaces(build_py):
    """Ship msg_defs/{msg,srv} inside the package, so bags decode with no ROS installed."""

    def run(self):
        super().run()
        target = Path(self.build_lib) / PACKAGE / 'io' / 'interfaces'
        for sub in ('msg', 'srv'):
            shutil.rmtree(target / sub, ignore_errors=True)
            shutil.copytree(Path('msg_defs') / sub, target / sub)


def _ros2_run_wrappers():
    """The pip/venv layout's ``lib/driver_sim/<node>``, where ``ros2 run`` looks: each execs
    the console script pip puts in ``<prefix>/bin``. Only in wheels: a colcon build installs
    the entry points in lib/driver_sim itself (setup.cfg)."""
    if not {'bdist_wheel', 'editable_wheel'} & set(sys.argv):
        return []
    out = Path('build') / 'ros2_run'
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name in NODES:
        path = out / name
        path.write_text('#!/bin/sh\n# `ros2 run driver_sim %s` in a pip/venv install: the '
                        'console script in <prefix>/bin\nexec "$(dirname "$0")/../../bin/%s" '
                        '"$@"\n' % (name, name))
        path.chmod(0o755)
        files.append(str(path))
    return [('lib/' + PACKAGE, files)]


def _data_files():
    files = [
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', sorted(glob('launch/*.launch.py'))),
        *_ros2_run_wrappers(),
    ]
    for sub in ('', '/drivers', '/experiments', '/roads', '/can'):
        found = sorted(glob('params' + sub + '/*.*'))
        if found:
            files.append(('share/' + PACKAGE + '/params' + sub, found))
    return files


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, PACKAGE + '.*']),
    package_data={PACKAGE: ['py.typed'], PACKAGE + '.experiment': ['dds/*.xml']},
    data_files=_data_files(),
    python_requires='>=3.10',
    install_requires=['numpy', 'scipy', 'pyyaml', 'rosbags', 'statsmodels', 'mcap'],
    extras_require={'can': ['python-can', 'cantools'], 'plots': ['matplotlib'],
                    'dask': ['dask[distributed]'],
                    # display/: the view (Panda3D), sound output, desk mode, game wheels
                    # (SDL), replay video (PyAV)
                    'display': ['panda3d==1.10.16', 'pygame==2.6.1', 'av==18.1.1']},
    zip_safe=True,
    cmdclass={'build_py': BuildWithInterfaces},
    maintainer='driver_sim developers',
    maintainer_email='driver-sim@example.org',
    description='Driver-in-the-loop simulator and driver steering identification (Odhams 2006).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['driver-sim = driver_sim.cli:main']
        + [f'{name} = {target}' for name, target in NODES.items()],
    },
)
