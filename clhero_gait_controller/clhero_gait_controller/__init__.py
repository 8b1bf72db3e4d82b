"""clhero_gait_controller: the gait pattern interface, the command interface and the Clhero_robot
FSM library (plus the patterns written with it and the control terminal), thesis ch. 4.

ROS-free core: pattern_args, fsm, command_gate, gait_manager, gait_math, response_codes,
terminal_menu. ROS shells: gait_pattern_interface, command_interface, clhero_robot, pattern_host,
patterns.*, commander, control_terminal. The robot's geometry and conventions are clhero_core's.
"""
