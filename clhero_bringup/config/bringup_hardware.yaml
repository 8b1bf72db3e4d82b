# clhero_bringup profile "hardware": the real robot (Maxon MCD EPOS 60 W drives on CAN).
# Mirrored by launch/hardware.launch.py. Same gait controller chain as "sim", on wall time.
description: EPOS/CAN hardware interface, gait pattern interface, command interface, all gait patterns
use_sim_time: false
processes:
  - name: hw_control_interface
    package: clhero_hw_control
    executable: hw_control_interface
    parameter_files: [clhero_hw_control/config/hw_control.yaml]
  - name: gait_pattern_interface
    package: clhero_gait_controller
    executable: gait_pattern_interface
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml]
  - name: command_interface
    package: clhero_gait_controller
    executable: command_interface
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml]
  - name: gait_patterns
    package: clhero_gait_controller
    executable: gait_patterns
    arguments: [--patterns, "stand_up,lay_down,alternating_tripod,turn,step_climb,check_mode,offset_setting"]
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml,
                      clhero_gait_controller/config/patterns.yaml]
  - name: legs_odometry
    package: clhero_odom
    executable: legs_odometry
    parameter_files: [clhero_odom/config/clhero_odom.yaml]
  - name: robot_frames           # /robot_description, /tf_static, the legs on /tf (docs/mapping.md)
    package: clhero_sim_control
    executable: robot_frames
  - name: clhero_vel_interface
    package: clhero_teleop
    executable: clhero_vel_interface
    parameter_files: [clhero_teleop/config/vel_interface.yaml]
