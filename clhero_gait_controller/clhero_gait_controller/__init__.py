"""clhero_gait_controller: the gait pattern interface, the command interface and the Clhero_robot
FSM library (plus the patterns written with it).

ROS-free core: robot_geometry, angles, pattern_args, fsm, leg_commands, command_gate,
gait_manager, response_codes. ROS shells: gait_pattern_interface, command_interface,
clhero_robot, patterns.*.
"""
