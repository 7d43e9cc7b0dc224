cmake_minimum_required(VERSION 3.16)
project(cleanbot_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/PoseGraphNode.msg"
  "msg/PoseGraphEdge.msg"
  "msg/PoseGraphUpdate.msg"
  "msg/DirtMap.msg"
  "msg/DirtSensorReading.msg"
  "msg/CoverageFigures.msg"
  "msg/WeightedRegion.msg"
  "srv/SaveTrajectory.srv"
  "srv/ExportMap.srv"
  "srv/SolveTour.srv"
  "srv/SetSeed.srv"
  "srv/SpreadDirt.srv"
  "srv/GetDirtMap.srv"
  "srv/ScanObject.srv"
  "srv/PlanCleaning.srv"
  "action/PlanCoverage.action"
  "action/ExecuteTrajectory.action"
  "action/CleanTable.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs nav_msgs sensor_msgs trajectory_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
