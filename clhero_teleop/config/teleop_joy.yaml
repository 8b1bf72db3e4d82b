# clhero_teleop_joy (clhero_teleop): a gamepad drives the gait patterns (thesis 9.2).
clhero_teleop_joy:
  ros__parameters:
    mapping_file: ""          # a pad mapping YAML; "" = the package's pad_rumblepad2.yaml
    joy_timeout_s: 0.5        # a pad silent this long counts as released (joy_node repeats at 20 Hz)
    rate_hz: 20.0             # how often the pad is looked at [Hz of wall time]
    use_sticks: false         # true: the sticks drive cmd_vel (the cmd_vel interface) instead of patterns
