<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>clhero_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the CLHeRo: the profiles (sim, hil, hardware, teleop), their launch files and the clhero_bringup executable that starts a profile's processes.</description>
  <maintainer email="clhero@clhero-robot.org">clhero developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>clhero_core</exec_depend>
  <exec_depend>clhero_gait_controller</exec_depend>
  <exec_depend>clhero_sim_control</exec_depend>
  <exec_depend>clhero_hw_control</exec_depend>
  <exec_depend>clhero_odom</exec_depend>
  <exec_depend>clhero_teleop</exec_depend>
  <exec_depend>clhero_test_bench</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- the recorder: mcap (PyPI, requirements-common.txt; no rosdep key) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
