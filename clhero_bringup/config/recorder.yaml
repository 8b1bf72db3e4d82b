# The recorder (ros2 run clhero_bringup record; clhero_bringup <profile> --record DIR): what it
# records and how it writes (docs/recording.md).
recorder:
  ros__parameters:
    output: ""                      # '' = recording_<date>_<time>.mcap in the working folder
    topics: [legs_command, legs_state, gait_manager_status, pattern_state, pattern_command, joint_states, imu,
             ground_truth/odom, legs_odom, legs_odom/thesis, legs_odometry/resets, cmd_vel, joy, operator_link,
             emergency_stop_active, /diagnostics, /clock, scan, map, /tf, /tf_static]
    queue_depth: 500                # per topic [messages]: 2.5 s of 200 Hz leg states
    flush_period_s: 1.0             # a crash loses at most the last second
    discovery_period_s: 0.5
    diagnostics_period_s: 1.0
    record_parameters: true
    profile: ""
    compression: zstd
    chunk_size_bytes: 4194304
    fsync: true
