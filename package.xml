<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>residual_estimator_ros</name>
  <version>0.1.0</version>
  <description>
    On-line residual gas estimation for engine test cells (SAE 2008-01-0093, Sinnamon and Sellnau):
    cylinder-pressure estimator with polytropic auto-pegging, real-time RGF model, accuracy studies,
    simulated multi-cylinder test cell, MCAP recording and replay.
  </description>
  <maintainer email="rgf-dev@example.org">residual_estimator developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every module the code imports at run time (rosdep keys; the PyPI pins are in requirements/). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>residual_estimator_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-asammdf-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <!-- Test only: independent readers and references (see README, Dependencies and why). -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-cantera-pip</test_depend>
  <test_depend>python3-websockets-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
