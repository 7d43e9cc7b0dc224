<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cleanbot_models</name>
  <version>0.1.0</version>
  <description>The robots and the world as data: the PR2 description and sponge, scenarios and their lookup, the odometry motion model, the floor grid and cleaning unit, planar pose helpers. No rclpy, no pybullet.</description>
  <maintainer email="cleanbot@example.org">cleanbot developers</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>cleanbot_tools</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
