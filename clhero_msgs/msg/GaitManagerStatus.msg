# State of the gait pattern interface, published latched (transient local, depth 1) on
# `gait_manager_status` on every change.

std_msgs/Header header
# Names of the registered patterns, in registration order.
string[] registered_patterns
# Details of each registered pattern, same order.
PatternInfo[] patterns
# Name of the active pattern; empty when none is active.
string active_pattern
# FSM state the active pattern reports (0 = idle; -1 = not reported yet or no active pattern).
int32 active_state
# True while the active pattern is paused.
bool paused
# The operator the active walk is tied to (operator_link); empty = none or the robot itself.
string walk_operator_id
# When the active pattern or its FSM state last changed.
builtin_interfaces/Time last_transition_time
# Human-readable account of the last change (e.g. why a pattern was unregistered).
string last_event
