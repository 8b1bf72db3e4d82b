# Published by the command interface on `lockstep_tick` when a tick waits for a participant that
# is not a pattern (lockstep simulation): everything that participant needs to decide on it.

# stamp: the tick that waits [sim time].
std_msgs/Header header
# The participants not heard for this tick yet.
string[] waiting_for
# Every participant of the barrier, the patterns its pattern processes run and how many
# pattern_state messages each one had published as of the previous tick: a participant that
# decides on pattern states has all of them once it has seen the sequence one less.
string[] participants
string[] patterns
uint32[] states_published
# The highest order id every pattern process has received.
uint64 order_id
# Set when the barrier gave up on participants (not heard for lockstep_timeout_s of wall time):
# who, and that the legs were halted. Empty otherwise.
string fault
