"""clhero_hw_control: the EPOS2-over-CAN actuator interface (not written yet)."""
