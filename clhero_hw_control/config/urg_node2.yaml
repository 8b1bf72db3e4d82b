# The Hokuyo URG-04LX-UG01 on the robot (thesis 10.1, Fig. 10.1), run by Hokuyo's ROS 2 driver
# urg_node2 (docs/mapping.md "On the robot"). The frame and the scan are those of the simulated
# laser (clhero_sim_control/laser.py): the same `scan` in the same `laser` frame on both paths.
urg_node2:
  ros__parameters:
    serial_port: /dev/ttyACM0      # the URG-04LX-UG01 on USB 2.0 (a CDC-ACM device)
    serial_baud: 115200
    frame_id: laser
    calibrate_time: false
    synchronize_time: false
    publish_intensity: false       # the URG-04LX measures no intensities
    publish_multiecho: false
    angle_min: -2.0862138          # step 44 of 1024, the first of its 683 beams [rad]
    angle_max: 2.0984857           # step 726 [rad]
    skip: 0
    cluster: 1
