"""clhero_teleop: control terminal, joystick and cmd_vel interfaces (not written yet)."""
