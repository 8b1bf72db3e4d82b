# An order from the gait pattern interface to one pattern node, broadcast on `pattern_command`.
# Every pattern ignores the messages whose pattern_name is not its own.

string ORDER_START = "start"
string ORDER_STOP = "stop"
string ORDER_PAUSE = "pause"
string ORDER_CONTINUE = "continue"
string ORDER_UPDATE_ARGS = "update_args"
string ORDER_FORCE_STATE = "force_state"

std_msgs/Header header
# Name of the pattern the order is for.
string pattern_name
# One of the ORDER_* constants.
string order
# Already validated arguments as "name: value, name: value" text (update_args and start), or the
# target state id (force_state). Empty otherwise.
string args
# Set by the gait pattern interface: one number per order, increasing (0 = not numbered).
uint64 order_id
# Lockstep simulation: the order acts at the first tick (leg state) stamped after this sim time
# [ns], so that an order decided on one tick acts on the next whatever the machine's timing;
# -1 = as soon as it arrives.
int64 act_after_ns -1
