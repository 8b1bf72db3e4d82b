<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>clhero_hw_control</name>
  <version>0.1.0</version>
  <description>The CLHeRo's EPOS drives (MCD EPOS 60 W, EPOS2) over CANopen: the hardware actuator interface, hw_check, the drive emulator and the CAN hub.</description>
  <maintainer email="clhero@clhero-robot.org">clhero developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>clhero_msgs</exec_depend>
  <exec_depend>clhero_core</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <exec_depend>python3-canopen</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
