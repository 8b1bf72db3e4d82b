# Measured state of the six legs, published by the actuator interface on `legs_state` and relayed
# by the command interface to the patterns on `legs_state_com`. Index i is leg i + 1.

# stamp: when the state was measured (node clock: sim time in simulation).
std_msgs/Header header
# [rad] Leg angle wrapped to [0, 2*pi).
float64[] pos
# [rad/s] Leg angular velocity, positive = walking-forward sense.
float64[] vel
# [N m] Leg-side torque (joint effort), positive = walking-forward sense.
float64[] torq
# [A] Raw motor current where the driver measures it (hardware); empty where it does not (simulation).
float64[] current
# Per leg: true when its angle is referenced (homed, thesis 7.5); false while it is not (never
# homed, or its drive rebooted and its encoder restarted). Empty where every angle is true (simulation).
bool[] homed
