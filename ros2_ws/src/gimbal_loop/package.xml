<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gimbal_loop</name>
  <version>0.1.0</version>
  <description>The closed loop wired once (plant, controller, outer loop, sensors) and run without DDS: the Python and compiled offline loops, the paper experiments, studies and Monte Carlo.</description>
  <maintainer email="founding.engineer@gimbal-stack.dev">Founding Engineer</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>gimbal_model</exec_depend>
  <exec_depend>gimbal_sim</exec_depend>
  <exec_depend>gimbal_control</exec_depend>
  <exec_depend>los_stabilizer</exec_depend>
  <exec_depend>gimbal_analysis</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
