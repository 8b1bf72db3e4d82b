# An operator's front end is alive (control terminal, a remote script): published on
# `operator_heartbeat` every operator heartbeat period (best effort: the newest one matters).
# The robot times each operator by the arrival of its heartbeats on its own clock; the stamp is
# the operator's clock, for a person reading a recording only (two machines' clocks differ).

# Who: the operator_id the front end gives with its orders (GaitPatternControl.operator_id).
string operator_id
builtin_interfaces/Time stamp
# Counts up from 0 with every heartbeat of this operator (a gap shows lost heartbeats).
uint32 sequence
