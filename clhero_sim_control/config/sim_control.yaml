# Defaults of sim_control_interface (the MuJoCo actuator interface).
sim_control_interface:
  ros__parameters:
    leg_shape: c160                    # c160 (fiberglass, 160 mm) or c200 (200 mm)
    timestep: 0.001                    # physics step [s]
    control_period: 0.005              # drives' profile/torque law [s] (200 Hz); the PD acts every step
    real_time_factor: 1.0              # 0 = as fast as possible
    max_relay_lag_s: 0.05              # wait when the patterns' newest leg state is older [s of sim time]
                                       # (the stack cannot keep up); 0 = never wait
    command_timeout_s: 0.25            # legs halt after this long without legs_command [s of sim time]
                                       # (five missed 20 Hz keep-alives of the command interface)
    legs_state_rate_hz: 200.0          # [Hz of sim time]
    joint_state_rate_hz: 50.0
    ground_truth_rate_hz: 50.0
    imu_rate_hz: 50.0
    scan_rate_hz: 10.0                 # the laser's scans (its 10 revolutions per second); 0 = off
    clock_rate_hz: 50.0                # /clock: the granularity of every sim-time timer and loop (20 ms);
                                       # each tick costs every node on sim time ~0.15 ms of CPU here;
                                       # 100 halves the granularity and costs ~20 % of the speed at 10x
    status_rate_hz: 10.0               # ~/status [Hz of wall time]
    initial_pose: lying                # lying (legs up, chassis on the floor) or standing
    world: flat                        # terrain: flat, slope, step, stairs, uneven, obstacles, with
                                       # parameters as kind:name=value,... (terrain.py)
    ground_truth_frame: world
    base_frame: base_link
    start_paused: false
    laser_frame: laser                 # the Hokuyo URG-04LX (laser.py): frame of `scan`
    scan_listeners_expected: [""]      # lockstep: nodes taking every scan, awaited at the start (--slam: slam)
    laser_noise: true                  # its documented accuracy as noise
    laser_noise_seed: 1
    viewer: false                      # MuJoCo's live viewer (needs a display)
    render_folder: ""                  # PNG frames here ('' = off)
    render_period_s: 0.5               # [s of sim time]
    render_width: 640
    render_height: 360
    render_camera_distance: 1.4        # tracking camera [m]
    render_camera_elevation_deg: -22.0
    render_camera_azimuth_deg: 140.0   # front-left; 90 looks along +y, at the right side
    render_video_file: ""              # animated GIF of the frames, written at shutdown
    position_gain: 100.0               # drive PD [N m/rad]
    velocity_gain: 2.0                 # [N m s/rad]
    hold_integral_gain: 200.0          # while holding [N m/(rad s)]
    hold_integral_limit: 4.0           # [N m]
    max_following_error: 0.5           # [rad]
    default_acceleration: 1200.0       # profile when a command gives none [rad/s^2]
    leg_stiffness: 8166.0              # leg compliance [N/m]
    leg_damping: 100.0                 # [N s/m]
    floor_friction: 0.9
    leg_contact_rows: 1                # collision capsule rows per leg (1 or 2)
    # The test bench (docs/test-bench.md): motion capture (clhero_bringup --bench turns it on) and,
    # in the treadmill world, the belt's motor.
    mocap: false
    mocap_rate_hz: 120.0               # [Hz of sim time], at the first control period on its schedule
    mocap_latency_s: 0.005             # a capture goes out this long after it [s of sim time]
    mocap_position_noise_m: 0.0002     # per axis, one standard deviation [m]
    mocap_angle_noise_rad: 0.001       # one standard deviation [rad]
    mocap_seed: 1
    robot_tracker: clhero
    bench_tracker: test_bench
    capture_frame: world
    belt_set_point_timeout_s: 0.5      # [s of sim time]
    belt_set_point_delay_s: 0.02       # a set-point acts this long after its capture [s of sim time]
    belt_state_rate_hz: 50.0
    belt_set_points_expected: false    # lockstep: await bench_control from the first capture (--bench)
    bench_log_expected: false          # lockstep: await bench_log's listening at the start (--bench)
