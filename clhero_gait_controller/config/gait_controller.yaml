# Defaults of the gait controller nodes (load with --ros-args --params-file).
gait_pattern_interface:
  ros__parameters:
    command_interface_timeout_s: 1.0   # wait for change_gait_pattern to answer [s]
    command_interface_discovery_timeout_s: 5.0  # wait for it to be discovered (start-up) [s]
    liveness_check_period_s: 0.5       # check for vanished pattern nodes [s]
    pattern_liveness_timeout_s: 2.0    # unregister a pattern gone from the graph and silent this long [s]
    operator_timeout_s: 1.0            # a walk ordered by an operator stops after this much of its silence [s]
    operator_check_rate_hz: 20.0       # check of the walk's operator [Hz]: the stop comes at most a period late
    operator_link_rate_hz: 2.0         # operator_link and /diagnostics [Hz]

command_interface:
  ros__parameters:
    state_relay_rate_hz: 200.0         # highest legs_state_com rate [Hz]
    command_resend_rate_hz: 20.0       # keep-alive re-send of the latched legs_command [Hz, on the actuator's
                                       # clock: sim time in simulation, steady otherwise]; 0 = never
    pattern_timeout_s: 0.5             # halt when the active pattern is silent this long [s]
    watchdog_rate_hz: 50.0             # silent-pattern check [Hz, 20-1000]: the halt comes at most one period late
    # max_leg_velocity [rad/s] and max_leg_acceleration [rad/s^2], both settable at run time: by
    # default the motor's limit at the leg (clhero_core.robot_geometry.MAX_LEG_VELOCITY, 38.0) and
    # clhero_core.leg_commands.MAX_LEG_ACCELERATION (5000); set them here to lower them.

# Every pattern node (Clhero_robot library) accepts these.
/**:
  ros__parameters:
    leg_state_timeout_s: 10.0          # leg-state getters wait this long for a first state [s]
                                       # (a stack starting on a busy machine needs seconds)
    command_answer_timeout_s: 1.0      # send_commands waits this long for an answer [s]
    heartbeat_rate_hz: 10.0            # pattern_state heartbeat [Hz]
    registration_retry_period_s: 0.5   # pause between registration attempts [s]
