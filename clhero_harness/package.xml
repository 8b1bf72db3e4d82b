<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>clhero_harness</name>
  <version>0.1.0</version>
  <description>Rigs around the simulated CLHeRo: the Python harness SimulatedRobot, the walk report (the main job), the gait study, and the gait controller demo.</description>
  <maintainer email="clhero@clhero-robot.org">clhero developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>clhero_msgs</exec_depend>
  <exec_depend>clhero_core</exec_depend>
  <exec_depend>clhero_gait_controller</exec_depend>
  <exec_depend>clhero_sim_control</exec_depend>
  <exec_depend>clhero_hw_control</exec_depend>
  <exec_depend>clhero_odom</exec_depend>
  <exec_depend>clhero_test_bench</exec_depend>
  <exec_depend>clhero_mapping</exec_depend>
  <exec_depend>clhero_bringup</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <!-- the studies: dask, distributed, optuna, tqdm (PyPI, requirements-common.txt; no rosdep keys) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
