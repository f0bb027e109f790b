# SPDX-License-Identifier: Apache-2.0
"""ament_python package: `pip install .` (no ROS needed) or `colcon build`."""

import shutil
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

PACKAGE = 'driver_sim'

NODES = {
    'road_server': 'driver_sim.nodes.road_server_node:main',
    'vehicle_dynamics': 'driver_sim.nodes.vehicle_dynamics_node:main',
    'lateral_error_monitor': 'driver_sim.nodes.lateral_error_node:main',
    'virtual_driver': 'driver_sim.nodes.virtual_driver_node:main',
    'recorder': 'driver_sim.nodes.recorder_node:main',
    'can_bridge': 'driver_sim.nodes.can_bridge_node:main',
    'wheel_emulator': 'driver_sim.nodes.wheel_emulator_node:main',
    'can_bridge_emulated': 'driver_sim.nodes.can_bridge_emulated_node:main',
    'driver_display': 'driver_sim.nodes.driver_display_node:main',
}


class BuildWithInterfaces(build_py):
    """Ship msg_defs/{msg,srv} inside the package, so bags decode with no ROS installed."""

    def run(self):
        super().run()
        target = Path(self.build_lib) / PACKAGE / 'io' / 'interfaces'
        for sub in ('msg', 'srv'):
            shutil.rmtree(target / sub, ignore_errors=True)
            shutil.copytree(Path('msg_defs') / sub, target / sub)


def _data_files():
    files = [
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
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
