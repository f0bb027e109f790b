# SPDX-License-Identifier: Apache-2.0
"""Every node executable and its entry point (setup.py installs them from this table).

Pure data, read by setup.py without importing the package: ``ros2 run driver_sim <name>``
in a colcon install, a console script and its ``lib/driver_sim`` wrapper after ``pip install``.
"""

NODES: dict[str, str] = {
    'road_server': 'driver_sim.nodes.road_server_node:main',
    'vehicle_dynamics': 'driver_sim.nodes.vehicle_dynamics_node:main',
    'lateral_error_monitor': 'driver_sim.nodes.lateral_error_node:main',
    'virtual_driver': 'driver_sim.nodes.virtual_driver_node:main',
    'recorder': 'driver_sim.nodes.recorder_node:main',
    'can_bridge': 'driver_sim.nodes.can_bridge_node:main',
    'wheel_emulator': 'driver_sim.nodes.wheel_emulator_node:main',
    'can_bridge_emulated': 'driver_sim.nodes.can_bridge_emulated_node:main',
    'driver_display': 'driver_sim.nodes.driver_display_node:main',
    'driver_identifier': 'driver_sim.nodes.driver_identifier_node:main',
}
