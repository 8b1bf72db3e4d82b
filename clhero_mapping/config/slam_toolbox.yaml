# slam_toolbox (the successor of gmapping on ROS 2) configured for the CLHeRo, where it is
# installed (apt: ros-jazzy-slam-toolbox): clhero_bringup <profile> --slam slam_toolbox starts its
# async_slam_toolbox_node with this file instead of the suite's embedded SLAM (docs/mapping.md).
# The figures follow the thesis' gmapping set-up (ch. 10: the URG-04LX's 5.5 m as maxUrange) and
# the embedded SLAM's defaults (clhero_mapping/config/slam.yaml): the same frames, the same cell.
slam_toolbox:
  ros__parameters:
    mode: mapping
    odom_frame: odom               # the leg odometry's odom -> base_link (legs_odometry)
    map_frame: map
    base_frame: base_link
    scan_topic: /scan              # urg_node2 on the robot, the simulated URG-04LX in MuJoCo
    resolution: 0.05               # [m]
    min_laser_range: 0.35          # [m] the legs swing through the scan plane at 0.21-0.28 m
    max_laser_range: 5.5           # [m] the thesis' maxUrange
    minimum_travel_distance: 0.2   # [m] a scan is used after this much travel (slam.yaml's keyframe_distance_m)
    minimum_travel_heading: 0.15   # [rad] or this much turn
    minimum_time_interval: 0.1     # [s] every scan at the URG's 10 Hz may be used
    map_update_interval: 5.0       # [s] the map published as often as the embedded SLAM's map_period_s
    transform_publish_period: 0.05 # [s] map -> odom
    transform_timeout: 0.2         # [s]
    tf_buffer_duration: 30.0       # [s]
    do_loop_closing: true
    loop_search_maximum_distance: 3.0  # [m] slam.yaml's loop_search_radius_m
    use_scan_matching: true
    throttle_scans: 1
