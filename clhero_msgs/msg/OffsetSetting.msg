# Declares the current angle of some legs (homing: encoders are relative). Published by the
# offset configuration pattern on `offset_setting`, applied by the hardware actuator interface.

# Leg ids, 1..6.
uint8[] leg_id
# [rad] The angle each listed leg is to be declared to be at right now, in [0, 2*pi).
float64[] actual_pos
