# Heartbeat and FSM state of one pattern node, published on `pattern_state` by the Clhero_robot
# library at a steady rate and on every change. The command interface uses it to detect an active
# pattern that stopped talking; the gait pattern interface reports the FSM state in its status.

uint8 STATUS_STOPPED = 0
uint8 STATUS_ACTIVE = 1
uint8 STATUS_PAUSED = 2

# stamp: node clock (sim time in simulation) when the heartbeat was sent.
std_msgs/Header header
string pattern_name
# One of the STATUS_* constants.
uint8 status
# The FSM state currently running (0 = the idle state).
int32 active_state
# Messages this pattern has published before this one (heartbeats included): a reader that has
# seen sequence N has every earlier message it was going to get (lockstep_driver.py).
uint32 sequence
