# The unified command for all six legs, published by the command interface on `legs_command`
# and executed by the actuator interface (MuJoCo or the EPOS drives). Index i is leg i + 1
# (leg layout: clhero_gait_controller.robot_geometry). Every array holds exactly six values; an
# actuator interface drops a command of any other size (the arrays are unbounded so that it can
# see the size that was sent). Angles follow the suite convention: 0 = leg perpendicular to the
# ground (robot standing tallest), positive = walking-forward sense.

# stamp: when the command interface accepted the command (node clock: sim time in simulation).
std_msgs/Header header
# The pattern whose request produced this command; empty for halts issued by the command
# interface itself (change of pattern, emergency stop, silent pattern).
string source_pattern

# [rad] Target leg angle in [0, 2*pi); used where position_command is true.
float64[] pos
# [rad/s] Velocity. Velocity command: the set-point. Position command: |vel| is the profile
# speed and its sign the turning sense (positive = forward) used to reach pos.
float64[] vel
# [rad/s^2] Profile acceleration (> 0); meaningful where new_acel_profile is true.
float64[] acel
# [rad/s^2] Profile deceleration (> 0); meaningful where new_acel_profile is true.
float64[] decel
# True where acel/decel carry a new profile to upload; false keeps the actuator's last profile.
bool[] new_acel_profile
# True = position command (go to pos), false = velocity command (turn at vel).
bool[] position_command
