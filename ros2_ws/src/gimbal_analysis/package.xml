<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gimbal_analysis</name>
  <version>0.1.0</version>
  <description>Bag recording, recovery and analysis of the gimbal stack: the recorder, scenario commander, bag player and live-view (Foxglove) nodes, bag reading and reindexing, metrics, plots and reports.</description>
  <maintainer email="founding.engineer@gimbal-stack.dev">Founding Engineer</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>gimbal_ros</exec_depend>
  <exec_depend>gimbal_model</exec_depend>
  <exec_depend>gimbal_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- gimbal_view: the Foxglove SDK (pip: foxglove-sdk, pinned in requirements.txt) -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-websockets</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
