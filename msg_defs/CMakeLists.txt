cmake_minimum_required(VERSION 3.16)
project(driver_sim_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DriverEstimate.msg"
  "msg/DriverInternals.msg"
  "msg/FrameTiming.msg"
  "msg/LateralError.msg"
  "msg/Pedals.msg"
  "msg/Road.msg"
  "msg/StepAck.msg"
  "msg/SteerCommand.msg"
  "msg/TorqueDemand.msg"
  "msg/TrialEvent.msg"
  "msg/VehicleState.msg"
  "msg/WheelState.msg"
  "srv/SelectSteeringSource.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
