# Pad mapping of clhero_teleop_joy: a Logitech RumblePad 2 as the original teleop read it
# (sensor_msgs/Joy from joy_node: axes 4/5 the d-pad, buttons 0-11 as printed on the pad minus one).
# A trigger is a button, an axis beyond a threshold in one sense, or buttons held together.
enable_button: 6          # LT (button 7 on the pad): hold it to move; -1 = no enable button
actions:
  forward:
    pattern: alternating_tripod
    args: "direction: forward, steering: 0.0"
    trigger: {axis: 5, sense: 1, threshold: 0.5}     # d-pad up
  backward:
    pattern: alternating_tripod
    args: "direction: backward, steering: 0.0"
    trigger: {axis: 5, sense: -1, threshold: 0.5}    # d-pad down
  turn_left:
    pattern: turn
    args: "direction: left"
    trigger: {axis: 4, sense: 1, threshold: 0.5}     # d-pad left
  turn_right:
    pattern: turn
    args: "direction: right"
    trigger: {axis: 4, sense: -1, threshold: 0.5}    # d-pad right
  stand_up:
    pattern: stand_up
    trigger: {button: 3}                             # button 4
  lay_down:
    pattern: lay_down
    trigger: {button: 1}                             # button 2
  offset_setting:                                    # the four front buttons together (deliberate)
    pattern: offset_setting
    trigger: {buttons: [4, 5, 6, 7]}
sticks:                   # stick mode (use_sticks: true): velocities for the cmd_vel interface
  linear_axis: 1          # left stick, up = forward
  angular_axis: 2         # right stick, left = turn left
  max_linear: 0.15        # [m/s]
  max_angular: 0.5        # [rad/s]
  dead_zone: 0.15
