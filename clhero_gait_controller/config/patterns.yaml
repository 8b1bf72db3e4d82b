# Parameters of the gait pattern nodes (the library's own are in gait_controller.yaml).
stand_up:
  ros__parameters:
    in_position_tolerance: 0.0349      # 2 deg: a leg this close to 0 has stood up [rad]
lay_down:
  ros__parameters:
    in_position_tolerance: 0.0349      # 2 deg [rad]
alternating_tripod:
  ros__parameters:
    in_position_tolerance: 0.0873      # 5 deg: switch phases once every leg is this close [rad]
    # gait_params_file (a gait file, gait_search's best.yaml, for its default args; "" = none) is
    # given by clhero_bringup --gait-params to the whole pattern process: a value here, for this
    # node alone, would win over it.
turn:
  ros__parameters:
    in_position_tolerance: 0.0873      # 5 deg [rad]
step_climb:
  ros__parameters:
    in_position_tolerance: 0.0873      # 5 deg [rad]
offset_setting:
  ros__parameters:
    in_position_tolerance: 0.0349      # 2 deg (the original's) [rad]
