"""Topic and service names of the clhero chain (relative, so that a namespace applies to the whole chain)."""

from __future__ import annotations

LEGS_COMMAND = "legs_command"
LEGS_STATE = "legs_state"
LEGS_STATE_COM = "legs_state_com"
PATTERN_COMMAND = "pattern_command"
PATTERN_STATE = "pattern_state"
GAIT_MANAGER_STATUS = "gait_manager_status"
EMERGENCY_STOP_ACTIVE = "emergency_stop_active"
OFFSET_SETTING = "offset_setting"
REGISTER_GAIT_PATTERN = "register_gait_pattern"
GAIT_PATTERN_CONTROL = "gait_pattern_control"
CHANGE_GAIT_PATTERN = "change_gait_pattern"
LEG_COMMAND_REQUEST = "leg_command_request"
EMERGENCY_STOP = "emergency_stop"
OPERATOR_HEARTBEAT = "operator_heartbeat"
OPERATOR_LINK = "operator_link"
#: Lockstep simulation (clhero_core.lockstep): acknowledgements in, the waiting tick out.
LOCKSTEP_ACK = "lockstep_ack"
LOCKSTEP_TICK = "lockstep_tick"
#: diagnostic_msgs' aggregate topic: absolute, as every ROS diagnostics tool expects it.
DIAGNOSTICS = "/diagnostics"
#: The leg odometry's estimates (clhero_odom) and the laser's scans (ch. 10): the SLAM's two inputs.
LEGS_ODOM = "legs_odom"
SCAN = "scan"
#: The test bench (clhero_test_bench, thesis ch. 11): the belt's set-point and what it runs at.
BELT_SET_POINT = "belt/set_point"
BELT_STATE = "belt/state"


def mocap_pose_topic(tracker: str) -> str:
    """A motion-capture trackable's pose, as the vrpn_mocap driver names it (absolute)."""
    return f"/vrpn_mocap/{tracker}/pose"
