# Published by sim_control_interface (about 10 Hz wall time): how the simulation is running.

# stamp: simulation time.
std_msgs/Header header
float64 sim_time
# Real-time factor measured over the last status period, and the one asked for (0 = as fast as possible).
float64 real_time_factor
float64 target_real_time_factor
bool paused
uint64 physics_steps
# Header stamp of the last LegCommand that changed a drive's command (re-sends are not counted),
# when its message reached the node and when the physics applied it, on this host's CLOCK_MONOTONIC
# [s] (for latency measurements).
builtin_interfaces/Time last_command_stamp
float64 last_command_received_monotonic_s
float64 last_command_applied_monotonic_s
# legs_state messages published so far.
uint64 legs_state_count
# Commands that changed a drive's command so far (the one reported above is the latest of them).
uint64 commands_applied
# How often the command watchdog has halted every leg (no legs_command for command_timeout_s of sim time).
uint32 command_timeouts
# Wall time the simulation has waited for the command interface's relay (legs_state_com) to catch up
# [s] (max_relay_lag_s): 0 when the stack keeps up with the asked real-time factor.
float64 relay_wait_wall_s
# Lockstep (docs/simulation.md): whether the physics waits at each tick for the command
# interface's answer, the wall time it has waited in total [s], the ticks answered, and what went
# wrong last (the command interface not answering within lockstep_timeout_s: legs halted, the
# simulation running free until it answers again); empty when nothing did.
bool lockstep
float64 lockstep_wait_wall_s
uint64 lockstep_ticks
string lockstep_fault
