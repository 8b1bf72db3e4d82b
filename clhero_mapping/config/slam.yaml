# Defaults of the slam node (docs/mapping.md "SLAM"); clhero_bringup <profile> --slam starts it.
slam:
  ros__parameters:
    scan_topic: scan
    odom_topic: legs_odom
    map_frame: map
    odom_frame: odom
    min_range_m: 0.35              # the legs swing through the scan plane at 0.21-0.28 m
    max_range_m: 5.5               # the thesis' maxUrange for gmapping (10.2)
    keyframe_distance_m: 0.2
    keyframe_angle_rad: 0.15
    loop_search_radius_m: 3.0
    map_resolution_m: 0.05
    map_period_s: 5.0              # [s of wall time]
    odometry_buffer_s: 10.0
    lockstep: false                # a lockstep participant a lease ahead (clhero_bringup sets it in step)
    lockstep_lease_s: 1.0          # [s of sim time]
    laser_x_m: 0.25                # base_link -> laser (clhero_core/robot_geometry.py LASER_MOUNT_POSITION_M)
    laser_y_m: 0.0
    laser_yaw_rad: 0.0
