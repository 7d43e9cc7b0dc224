<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cleanbot_dirt</name>
  <version>0.1.0</version>
  <description>Learning where the dirt is: Poisson dirt maps (thesis ch. 6), cleaning-unit and dirt-sensor models (ch. 7), wiping (ch. 5).</description>
  <maintainer email="cleanbot@example.org">cleanbot developers</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>cleanbot_msgs</exec_depend>
  <exec_depend>cleanbot_tools</exec_depend>
  <exec_depend>cleanbot_models</exec_depend>
  <exec_depend>cleanbot_coverage</exec_depend>
  <exec_depend>cleanbot_slam</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
