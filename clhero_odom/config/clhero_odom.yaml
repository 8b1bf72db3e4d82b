# legs_odometry (clhero_odom): leg odometry of the CLHeRo (thesis ch. 8; docs/design-notes.md §9).
legs_odometry:
  ros__parameters:
    method: arc                    # arc (the leg's arc geometry and load model) | thesis (thesis 8.2.1)
    compare_methods: "thesis"      # also published on legs_odom/<method>, comma-separated ("" = none)
    odom_frame: odom
    base_frame: base_link
    publish_tf: true               # odom -> base_link on /tf (where tf2_msgs is installed)
    publish_rate_hz: 50.0          # of leg-state time; every leg state is integrated
    lockstep: false                # a lockstep simulation's participant (the sim profile sets it)
    lockstep_lease_s: 0.25         # the simulation runs at most this far ahead of the estimate [s of sim time]
    leg_shape: c160
    # Contact window (thesis eq. 8.17): where the leg can reach below the chassis bottom. The
    # defaults are the model's proven limits for the 160 mm leg (leg_geometry.contact_window):
    # 103.74 deg (the thesis' 103.7287 deg) and 278.25 deg (the model's C touches on its tip
    # from there; the thesis' 241.954 deg belongs to its 42 mm base height).
    max_take_off_angle: 1.81058
    min_landing_angle: 4.85633
    thesis_effective_radius_factor: 0.9125   # the original's R_eff / R (0.073 m / 0.080 m)
    leg_stiffness: 8166.0          # [N/m] radial, per leg (thesis: fibreglass C-leg)
    supported_weight: 60.26        # [N] 6.143 kg (chassis 5.771 kg, six 0.062 kg legs) x 9.81
    touch_down_time_constant: 0.05 # [s] a landing leg's share of the weight rises this slowly
    sideways_row_weight: 0.6       # no-skid rows against rolling rows (calibrated turning in place)
    max_time_step: 0.1             # [s] a longer gap between leg states is bridged, not integrated
    imu_mode: none                 # none | initial_heading | gyro (yaw rate fused with the legs')
    imu_topic: imu
    imu_timeout: 0.1               # [s] a gyro sample older than this is not fused
    gyro_variance: 0.0001          # [(rad/s)^2]
    position_variance_per_m: 0.0001    # [m^2 per m travelled]
    yaw_variance_per_rad: 0.001        # [rad^2 per rad turned]
    yaw_variance_per_m: 0.0001         # [rad^2 per m travelled]
    residual_scale: 0.02               # [m/s] leg disagreement that doubles the growth
    linear_velocity_variance: 0.0001   # [(m/s)^2]
    angular_velocity_variance: 0.001   # [(rad/s)^2]
    diagnostics_period: 1.0        # [s] of wall time
