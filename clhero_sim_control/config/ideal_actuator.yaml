ideal_actuator_interface:
  ros__parameters:
    state_rate_hz: 200.0                                # legs_state rate and integration step [Hz]
    initial_positions: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # leg angles at start-up [rad]
    command_timeout_s: 0.25                             # legs halt after this long without legs_command [s]
