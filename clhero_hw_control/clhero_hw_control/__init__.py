"""clhero_hw_control: the CLHeRo's EPOS drives over CANopen (hardware actuator interface, hw_check, emulator)."""
