<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>driver_sim</name>
  <version>0.1.0</version>
  <description>Driver-in-the-loop simulator and driver steering identification (Odhams 2006).</description>
  <maintainer email="driver-sim@example.org">driver_sim developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages (the PyPI wheels of requirements/ros.txt in the pip/venv layout) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>driver_sim_msgs</exec_depend>
  <!-- launch/driver_sim.launch.py (a full ROS 2 install; not on the package index) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- Python packages by their rosdep keys (ros/rosdistro rosdep/python.yaml, read
       2026-08-22); the versions this repository is tested with: requirements/core.txt -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <exec_depend>python3-cantools-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pygame</exec_depend>
  <!-- pip-only: statsmodels mcap dask panda3d av rich
       These have no rosdep key (2026-08-22); after `rosdep install`, run
       `pip install -r requirements/core.txt` (statsmodels: ARMAX noise models, mcap: bag
       salvage, dask: cluster batches, panda3d: the driver display, av: replay video,
       rich: the live view of `driver-sim watch`). -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>mcap-ros2-support</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
