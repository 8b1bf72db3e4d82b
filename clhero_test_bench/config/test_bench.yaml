# Defaults of the test bench's nodes (thesis ch. 11; docs/test-bench.md).
bench_control:
  ros__parameters:
    robot_tracker: clhero              # vrpn_mocap tracker names: /vrpn_mocap/<tracker>/pose
    bench_tracker: test_bench
    proportional_gain: 1.0             # belt speed per metre the robot is ahead [1/s]
    integral_gain: 0.3                 # [1/s^2]: the belt settles at the robot's walking speed
    derivative_gain: 0.0               # [1]
    max_belt_speed: 2.0                # [m/s] (thesis eq. 11.13: 763.94 rpm at 1:1)
    max_belt_acceleration: 2.0         # [m/s^2] (thesis 11.1.3), also when stopping
    pose_timeout_s: 0.25               # a silent trackable stops the belt [s] (30 captures at 120 Hz)
    safe_half_length_m: 0.6            # the safe zone around the bench's centre [m]
    safe_half_width_m: 0.3
    capture_half_length_m: 3.0         # the capture volume around its origin [m]
    capture_half_width_m: 2.0
    target_x_m: 0.0                    # where the robot is kept [m]
    pairing_tolerance_s: 0.002         # two trackables' poses of one capture frame [s]
    check_rate_hz: 20.0                # freshness check [Hz]
belt_drive:
  ros__parameters:
    port: /dev/ttyACM0                 # the Arduino (StandardFirmata)
    pwm_pin: 9                         # wired to the XY-14AS's speed input (docs/test-bench.md "Wiring")
    board_reset_wait_s: 5.0            # the Arduino resets when its port opens
    answer_timeout_s: 1.0
    query_period_s: 0.5
    calibration_speeds: [0.0, 2.0]     # [m/s]: measure the bench's (docs/test-bench.md "Calibrating the belt")
    calibration_duties: [0.001, 1.0]   # PWM duty of each
    rate_hz: 50.0
    max_acceleration: 2.0              # [m/s^2]
    set_point_timeout_s: 0.5           # a silent set-point stops the belt [s]
bench_log:
  ros__parameters:
    robot_tracker: clhero
    bench_tracker: test_bench
    log_folder: bench_logs
    log_name: bench
    target_x_m: 0.0
    speed_window_s: 0.25
    pairing_tolerance_s: 0.002
    lockstep: false                    # clhero_bringup --bench sets it beside a lockstep simulation
    lockstep_lease_s: 1.0              # [s of sim time]
