<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>clhero_teleop</name>
  <version>0.1.0</version>
  <description>Teleoperation of the CLHeRo: a gamepad (teleop_joy, joy_publisher) and the cmd_vel interface for navigation (clhero_vel_interface).</description>
  <maintainer email="clhero@clhero-robot.org">clhero developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>clhero_msgs</exec_depend>
  <exec_depend>clhero_core</exec_depend>
  <exec_depend>clhero_gait_controller</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- joy_publisher reads /dev/input with python3-evdev where it is installed (optional) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
