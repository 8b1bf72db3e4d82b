# clhero_vel_interface (clhero_teleop): cmd_vel -> tripod gaits (docs/design-notes.md §10).
clhero_vel_interface:
  ros__parameters:
    stamped: false                 # geometry_msgs/TwistStamped instead of Twist (Nav2's Jazzy default is Twist)
    cmd_vel_timeout_s: 0.5         # silence that stops the walk (as diff_drive_controller)
    control_rate_hz: 10.0
    leg_shape: c160
    ground_angle: 1.0472           # 60 deg: the sweep the gait starts from [rad]
    max_ground_angle: 1.7453       # 100 deg: the widest it widens to (the original's) [rad]
    max_air_velocity: 12.0         # [rad/s]
    max_ground_velocity: 1.6       # [rad/s] the range the calibration below was measured over
    min_linear_speed: 0.01         # [m/s]
    min_angular_speed: 0.01        # [rad/s]
    # The gait's calibration, measured on the MuJoCo robot (c160 legs; docs/design-notes.md §10).
    step_efficiency: 0.960         # walked / geometric half-step = 0.960 + 0.0387 / w (w in rad/s)
    slow_step_rad_per_s: 0.0387
    max_step_efficiency: 1.086
    effective_track_m: 0.73
    effective_arc_track_m: 0.88
    arc_speed_loss: 0.8
