# clhero_vel_interface (clhero_teleop): cmd_vel -> tripod gaits (docs/design-notes.md §10).
clhero_vel_interface:
  ros__parameters:
    stamped: false                 # geometry_msgs/TwistStamped instead of Twist (Nav2's Jazzy default is Twist)
    cmd_vel_timeout_s: 0.5         # silence that stops the walk (as diff_drive_controller)
    control_rate_hz: 10.0
    leg_shape: c160
    # The mapping's limits (ground_angle, max_ground_angle, max_air_velocity, max_ground_velocity,
    # min_linear_speed, min_angular_speed) and the gait's calibration measured on the MuJoCo robot
    # (step_efficiency, slow_step_rad_per_s, max_step_efficiency, effective_track_m,
    # effective_arc_track_m, arc_speed_loss; c160 legs, docs/design-notes.md §10) default to
    # clhero_teleop.velocity_mapping's MappingSettings and GaitCalibration: set one here to override.
