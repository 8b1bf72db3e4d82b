"""clhero_teleop: control terminal, joystick and cmd_vel interfaces (filled by a later issue)."""
