# Defaults of the emulated EPOS drives: epos_emulator (motor model) and hil_simulation (MuJoCo,
# node sim_control_interface). The wiring and the drive type match hw_control.yaml.
/**:
  ros__parameters:
    interface: socketcand              # the CAN hub (can_hub) on 127.0.0.1
    channel: can0
    host: 127.0.0.1
    port: 29536
    leg_nodes: [6, 5, 4, 3, 2, 1]
    mirrored_nodes: [1, 3, 5]
    drive_type: mcd_epos_60w           # the emulated drives: mcd_epos_60w (the robot's) or epos2
    enable_delay_s: 0.01               # the EPOS's switched on -> operation enabled time
    encoders_referenced: true          # false: encoders count from 0 at start (home with offset_setting)
    seed: 1
    silent_legs: [0]                   # faults at start (0 = none); at run time: ~/inject_fault
    weak_legs: [0]
    weak_factor: 0.2
    lost_frame_share: 0.0
