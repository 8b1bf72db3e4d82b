# clhero_bringup profile "sim": the CLHeRo in MuJoCo behind the full gait controller chain.
# Mirrored by launch/sim.launch.py (ros2 launch clhero_bringup sim.launch.py).
# Lockstep (docs/simulation.md "Lockstep"): the simulation, the command interface and the patterns
# run in step, ticks every 10 ms of sim time (the simulation's lockstep_rate_hz and the command
# interface's state_relay_rate_hz: the patterns' decision rate, their state loops' 100 Hz). Free
# running: clhero_bringup sim --free-running (every lockstep parameter false).
# The loop's nodes (simulation, command interface, patterns) share one process, each still a node
# of its own with its own parameters (docs/simulation.md "One process for the loop"); every entry
# in a process of its own: clhero_bringup sim --separate-processes.
description: MuJoCo simulation, gait pattern interface, command interface, all gait patterns
use_sim_time: true
processes:
  - name: sim_control_interface
    package: clhero_sim_control
    executable: sim_control_interface
    parameter_files: [clhero_sim_control/config/sim_control.yaml]
    use_sim_time: false          # it is the clock
    parameters:
      lockstep: true
      lockstep_rate_hz: 100.0
    cpus: [0]                    # the loop gets a CPU of its own (no pinning on 1 CPU)
  - name: gait_pattern_interface
    package: clhero_gait_controller
    executable: gait_pattern_interface
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml]
    use_sim_time: false          # its timers are all steady; on sim time it would handle every /clock
    cpus: rest
  - name: command_interface
    package: clhero_gait_controller
    executable: command_interface
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml]
    parameters:
      lockstep: true
      state_relay_rate_hz: 100.0   # the patterns' state loops run at 100 Hz (sim time): no need for more
      lockstep_participants: [legs_odometry]   # waited for from the first tick: it integrates every leg state
    shares_process_with: sim_control_interface
  - name: gait_patterns          # every pattern node in one process (each still its own node)
    package: clhero_gait_controller
    executable: gait_patterns
    arguments: [--patterns, "stand_up,lay_down,alternating_tripod,turn,step_climb,check_mode"]
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml,
                      clhero_gait_controller/config/patterns.yaml]
    parameters:
      lockstep: true
    shares_process_with: sim_control_interface
  - name: legs_odometry
    package: clhero_odom
    executable: legs_odometry
    parameter_files: [clhero_odom/config/clhero_odom.yaml]
    use_sim_time: false          # its stamps are the leg states' own; on sim time it would handle every /clock
    parameters:
      lockstep: true             # a lease ahead of the simulation: the same estimate at any speed and load
    cpus: rest
  - name: robot_frames           # /robot_description, /tf_static, the legs on /tf (docs/mapping.md)
    package: clhero_sim_control
    executable: robot_frames
    use_sim_time: false          # its stamps are joint_states' own
    cpus: rest
  - name: clhero_vel_interface
    package: clhero_teleop
    executable: clhero_vel_interface
    parameter_files: [clhero_teleop/config/vel_interface.yaml]
    cpus: rest                   # on sim time: the cmd_vel timeout is of sim time
