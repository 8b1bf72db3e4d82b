<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>clhero_sim_control</name>
  <version>0.1.0</version>
  <description>The simulated CLHeRo: its MuJoCo model and terrain worlds, the simulated actuator interface, the ideal kinematic legs, and the hardware-in-the-loop simulation (the emulated EPOS drives in front of MuJoCo).</description>
  <maintainer email="clhero@clhero-robot.org">clhero developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>clhero_msgs</exec_depend>
  <exec_depend>clhero_core</exec_depend>
  <exec_depend>clhero_hw_control</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <!-- pip: mujoco, numpy, matplotlib, pillow (requirements-common.txt); no rosdep keys for mujoco -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
