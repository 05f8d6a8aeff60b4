<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gimbal_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the gimbal servo stack: simulator, controller and stabilizer composed in one process and one executor.</description>
  <maintainer email="founding.engineer@gimbal-stack.dev">Founding Engineer</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>gimbal_ros</exec_depend>
  <exec_depend>gimbal_sim</exec_depend>
  <exec_depend>gimbal_control</exec_depend>
  <exec_depend>los_stabilizer</exec_depend>
  <exec_depend>gimbal_analysis</exec_depend>
  <exec_depend>gimbal_mavlink</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
