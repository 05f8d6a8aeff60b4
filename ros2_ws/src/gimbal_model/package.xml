<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gimbal_model</name>
  <version>0.1.0</version>
  <description>ROS-free model of the two-axis (azimuth/elevation) camera gimbal: D-H kinematics,
    closed-form Lagrangian dynamics with friction and mass imbalance, the linear-in-parameters
    regressor, and the Pinocchio truth model on a moving base (URDF).</description>
  <maintainer email="founding.engineer@gimbal-stack.dev">Founding Engineer</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pinocchio</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
