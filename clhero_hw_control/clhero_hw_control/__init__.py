"""clhero_hw_control: the EPOS2-over-CAN actuator interface (filled by a later issue)."""
