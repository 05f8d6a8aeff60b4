<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gimbal_mavlink</name>
  <version>0.1.0</version>
  <description>MAVLink gimbal protocol v2 endpoint: GIMBAL_MANAGER_SET_ATTITUDE / SET_PITCHYAW, DO_GIMBAL_MANAGER_PITCHYAW / CONFIGURE, DO_SET_ROI_LOCATION / NONE in; HEARTBEAT, GIMBAL_MANAGER_INFORMATION / STATUS and GIMBAL_DEVICE_ATTITUDE_STATUS out; the stack's gimbal-manager topics behind it.</description>
  <maintainer email="founding.engineer@gimbal-stack.dev">Founding Engineer</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>gimbal_model</exec_depend>
  <exec_depend>gimbal_ros</exec_depend>
  <exec_depend>los_stabilizer</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- pip: pymavlink, pinned in requirements.txt -->
  <exec_depend>python3-pymavlink-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
