# clhero_bringup profile "teleop": a gamepad for a running robot (start it beside sim, hil or
# hardware): the Joy source and the teleop node. On a full ROS install joy_node can replace
# joy_publisher (ros2 run joy joy_node).
description: gamepad teleoperation (joy_publisher from /dev/input, clhero_teleop_joy)
use_sim_time: false
processes:
  - name: joy_publisher
    package: clhero_teleop
    executable: joy_publisher
  - name: clhero_teleop_joy
    package: clhero_teleop
    executable: clhero_teleop_joy
    parameter_files: [clhero_teleop/config/teleop_joy.yaml]
