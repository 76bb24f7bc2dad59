<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>omni_vehicle</name>
  <version>0.1.0</version>
  <description>
    Simulation of a holonomic omnidirectional vehicle on Off-Center In-Line Orientable Wheel
    (OCILOW) pods: kinematics, constrained dynamics with Lagrange-multiplier traction
    diagnostics, tire rolling and turning resistance, motor controllers, MCAP recording and
    replay, and the actuator-sizing report of the reference manoeuvre.
  </description>
  <maintainer email="omni-vehicle@example.com">omni_vehicle developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
