# clhero_bringup profile "hil": hardware in the loop. The real robot's path (hw_control_interface,
# CANopen frames over a CAN bus) with the drives emulated and moved by MuJoCo: gait pattern ->
# command interface -> hw_control_interface -> CAN hub -> emulated MCD EPOS drives -> MuJoCo. On wall time,
# as the real robot; the simulation runs at 1x real time and still publishes ground truth, IMU
# and /clock. Mirrored by launch/hil.launch.py.
description: CAN hub, MuJoCo behind emulated MCD EPOS drives, EPOS/CAN hardware interface, gait pattern interface, command interface, all gait patterns
use_sim_time: false
processes:
  - name: can_hub
    package: clhero_hw_control
    executable: can_hub
  - name: sim_control_interface
    package: clhero_sim_control
    executable: hil_simulation
    parameter_files: [clhero_sim_control/config/sim_control.yaml, clhero_hw_control/config/epos_emulator.yaml]
    parameters:
      real_time_factor: 1.0
    cpus: [0]
  - name: hw_control_interface
    package: clhero_hw_control
    executable: hw_control_interface
    parameter_files: [clhero_hw_control/config/hw_control.yaml]
    parameters:
      interface: socketcand
      host: 127.0.0.1
      port: 29536
      channel: can0
      # The emulated drives share this machine with the whole stack: on 2 loaded cores a process
      # can stall for 0.3 s at start-up, and on a shared virtual machine its host can take a
      # virtual core away for a second (seen in CI: every drive faulted on a silent PC heartbeat),
      # which the robot's 0.25 s would report as a silent bus. The real robot's profile keeps
      # 0.25 s; the drives' heartbeat supervision is tested with it against the emulator
      # (tests/test_hw_bus.py).
      drive_heartbeat_timeout_s: 3.0
      pc_heartbeat_timeout_s: 3.0
      joint_state_rate_hz: 0.0     # the simulation publishes joint_states, with the legs' compressions
    cpus: rest
  - name: gait_pattern_interface
    package: clhero_gait_controller
    executable: gait_pattern_interface
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml]
    cpus: rest
  - name: command_interface
    package: clhero_gait_controller
    executable: command_interface
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml]
    parameters:
      state_relay_rate_hz: 100.0
    cpus: rest
  - name: gait_patterns
    package: clhero_gait_controller
    executable: gait_patterns
    arguments: [--patterns, "stand_up,lay_down,alternating_tripod,turn,step_climb,check_mode,offset_setting"]
    parameter_files: [clhero_gait_controller/config/gait_controller.yaml,
                      clhero_gait_controller/config/patterns.yaml]
    cpus: rest
  - name: legs_odometry
    package: clhero_odom
    executable: legs_odometry
    parameter_files: [clhero_odom/config/clhero_odom.yaml]
    cpus: rest
  - name: robot_frames           # /robot_description, /tf_static, the legs on /tf (docs/mapping.md)
    package: clhero_sim_control
    executable: robot_frames
    cpus: rest
  - name: clhero_vel_interface
    package: clhero_teleop
    executable: clhero_vel_interface
    parameter_files: [clhero_teleop/config/vel_interface.yaml]
    cpus: rest
