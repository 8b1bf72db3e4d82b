# A lockstep participant's acknowledgement (lockstep simulation, docs/simulation.md "Lockstep"),
# published on `lockstep_ack` to the command interface, which holds each tick's physics until
# every participant has acknowledged it.

# stamp: the tick (a leg state's sim-time stamp) this participant has finished acting on.
std_msgs/Header header
# Who acknowledges: a pattern process (its first pattern node's name) or another participant
# (a script driving the simulation, the cmd_vel interface).
string participant
# True for a process of gait patterns (it acknowledges every tick); false for any other
# participant.
bool pattern_process
# Pattern processes: the patterns they run (a script waits until every pattern it orders is in
# the barrier before it lets the first tick go), and how many pattern_state messages each one has
# published (its latest has PatternState.sequence one less), so that a participant deciding on
# pattern states knows when it has all of those of a tick.
string[] patterns
uint32[] states_published
# Pattern processes: the highest order id (PatternCommand.order_id) every pattern of the process
# has received (queued for its tick or applied). Other participants: the highest order id they
# issued that must be received before the tick completes.
uint64 order_id
# Participants that are not patterns need no tick up to and including this stamp [ns of sim time]
# (they decide at a coarser rate than the ticks); -1 = every tick.
int64 lease_until_ns -1
# The participant leaves the barrier (it is not waited for any more).
bool leaving
