<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cleanbot_coverage</name>
  <version>0.1.0</version>
  <description>Coverage of 3D surfaces by a redundant arm (thesis ch. 4) and the TSP/GTSP solver layer every planner uses.</description>
  <maintainer email="cleanbot@example.org">cleanbot developers</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>cleanbot_msgs</exec_depend>
  <exec_depend>cleanbot_tools</exec_depend>
  <exec_depend>cleanbot_models</exec_depend>
  <test_depend>cleanbot_sim</test_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
