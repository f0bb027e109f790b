# SPDX-License-Identifier: Apache-2.0
"""Start the driver_sim graph without the experiment runner (a full ROS 2 install).

    ros2 launch driver_sim driver_sim.launch.py steering:=virtual clock:=accelerated \
        driver:=/path/to/driver.yaml road:=random record:=true

Arguments (``ros2 launch driver_sim driver_sim.launch.py --show-args``): session, trial,
steering (human|virtual), clock (realtime|accelerated), driver, road
(random|curve_180|straight), record (true|false), out_dir; empty ones keep the session's
choice. The nodes, parameters and command lines are those the runner would start for one
trial (`driver_sim.experiment.standalone`); the trial starts when the road is published and
runs until the launch is stopped (Ctrl-C). Not tested with the launch packages themselves
(they are not on the package index); test/test_launch_file.py runs this file against
stand-ins of them and test/nodes/test_standalone_graph.py drives the graph it starts.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from driver_sim.experiment.standalone import LAUNCH_ARGUMENTS, standalone_graph


def _nodes(context, *_args, **_kwargs):
    values = {name: LaunchConfiguration(name).perform(context) for name in LAUNCH_ARGUMENTS}
    demo = Path(get_package_share_directory('driver_sim')) / 'params' / 'experiments' / 'demo.yaml'
    graph = standalone_graph(**values, default_session=demo)
    return [Node(package='driver_sim', executable=exe, ros_arguments=args, output='screen')
            for exe, args in graph.commands]


def generate_launch_description():
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=doc,
                                choices=list(choices) or None)
          for name, (default, choices, doc) in LAUNCH_ARGUMENTS.items()),
        OpaqueFunction(function=_nodes),
    ])
