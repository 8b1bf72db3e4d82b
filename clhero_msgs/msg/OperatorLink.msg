# What the robot hears of its operators, published by the gait pattern interface on
# `operator_link` at `operator_link_rate_hz` (best effort): an operator's front end reads here
# whether the robot hears it, and the robot is alive when these keep coming.

std_msgs/Header header
# The operator the active walk is tied to (it started or continued it); empty = none, or the
# walk was ordered from the robot itself.
string walk_operator_id
# Every operator heard lately, and how long ago its last heartbeat arrived [s, robot clock].
string[] operator_ids
float64[] silence_s
# Silence of the walk's operator that stops the walk [s].
float64 operator_timeout_s
