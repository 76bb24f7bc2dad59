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

  <!-- ROS packages: the package's imports (rclpy, messages, services, the ament index). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <!-- Python dependencies with a rosdep key (rosdistro rosdep/python.yaml). Without one, and so
       installed by the pip step of README "Using it on a full ROS 2 Jazzy install"
       (requirements-ros.txt): mcap, zstandard, lz4, llvmlite (and the tested numba version). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <!-- Tests: apt keys only (a pip rosdep key fails under Ubuntu 24.04's externally managed
       Python); mcap-ros2-support, rosbags and colcon come from requirements-test.txt. -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
