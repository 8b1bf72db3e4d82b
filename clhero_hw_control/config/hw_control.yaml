# Defaults of hw_control_interface (the EPOS drives over CANopen, docs/design-notes.md §8).
hw_control_interface:
  ros__parameters:
    drive_type: mcd_epos_60w           # the robot's drives (thesis §7); epos2; auto = by their identity 0x1018
    reset_faults_at_start: false       # faults are the operator's to clear (~/reset_faults)
    interface: socketcan               # python-can interface: socketcan, pcan, kvaser, slcan, socketcand, virtual
    channel: can0                      # can0 / PCAN_USBBUS1 / /dev/ttyACM0@1000000 ...
    bitrate: 1000000                   # [bit/s]; socketcan takes it from `ip link set can0 type can bitrate ...`
    host: 127.0.0.1                    # socketcand only
    port: 29536                        # socketcand only
    leg_nodes: [6, 5, 4, 3, 2, 1]      # node id of leg 1..6's drive (the original: node = 7 - leg)
    mirrored_nodes: [1, 3, 5]          # motors mounted turning opposite to their leg (legs 6, 4, 2)
    cycle_rate_hz: 200.0               # SYNC + PDO cycle and legs_state rate (the thesis robot: 8 Hz)
    pc_node_id: 100                    # node id of the PC's heartbeat, which the drives consume
    pc_heartbeat_period_s: 0.05
    pc_heartbeat_timeout_s: 0.25       # drives fault and quick-stop when the PC is silent this long
    drive_heartbeat_period_s: 0.1      # each drive's heartbeat (0x1017)
    drive_heartbeat_timeout_s: 0.25    # a drive silent this long is reported and the robot halted
    sdo_timeout_s: 0.3
    discovery_timeout_s: 10.0          # start-up waits this long for every drive to answer
    enable_timeout_s: 2.0
    max_following_error: 0.35          # [rad at the leg] (0x6065); the original disabled it
    quick_stop_deceleration: 200.0     # [rad/s^2 at the leg] (0x6085)
    max_profile_velocity_rpm: 12000    # 0x607F, the motor's rating (38 rad/s at the leg)
    default_acceleration: 1200.0       # [rad/s^2] when a command gives no profile (the library's default)
    command_timeout_s: 0.25            # legs halt after this long without legs_command [s]
    offsets_file: ""                   # '' = $XDG_STATE_HOME/clhero/leg_offsets.json
    diagnostics_rate_hz: 1.0
    joint_state_rate_hz: 50.0          # joint_states for the robot description's frames (docs/mapping.md)
