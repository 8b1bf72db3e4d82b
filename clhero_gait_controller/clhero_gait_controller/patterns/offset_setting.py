"""offset_setting: the offset configuration (homing) mode of the thesis (7.5).

The EPOS2's encoders are incremental, so after power-up the legs' angles are unknown. With the
chassis on the floor and the legs anywhere above it, every leg turns backwards until its motor
current passes a threshold: the leg has met the floor at the maximum take-off angle (103.7287 deg
for the 160 mm leg, where lifting the chassis takes the most torque) and its angle is declared
through `offset_setting` (clhero_msgs/OffsetSetting) to the hardware interface. The legs back off
by `back_off` and repeat the approach slower with a lower threshold (a finer declaration), then
go to the stand-by position.

States: 1 coarse approach -> 2 back off -> 3 fine approach -> 4 stand-by (holds). A leg that does
not reach its threshold within `approach_timeout` halts every leg and the mode ends in state 5
(failed, holding), saying which legs. The current is legs_state's `current` [A] where the
actuator measures it (hardware); elsewhere it is derived from the torque (the simulation).
Thresholds are signed as in the original: a leg pushing backwards into the floor draws a
negative current.
"""

from __future__ import annotations

import math
import time
from typing import Optional

from clhero_core.robot_geometry import ALL_LEGS, LEG_TORQUE_PER_AMPERE, THESIS_MAX_TAKE_OFF_RAD
from clhero_core.ros.topics import OFFSET_SETTING
from clhero_msgs.msg import OffsetSetting

from ..clhero_robot import ClheroRobot
from ..pattern_args import ArgSpec
from .common import SETTLING_TOLERANCE_DEG, STATE_RATE_HZ, declare_in_position_tolerance, move_and_wait

PATTERN_NAME = "offset_setting"
COARSE, BACK_OFF, FINE, STAND_BY, FAILED = 1, 2, 3, 4, 5

ARGS = [
    ArgSpec("coarse_velocity", "float", 0.25, minimum=0.01, maximum=2.0, unit="rad/s",
            description="Backward leg speed of the first approach"),
    ArgSpec("coarse_threshold", "float", 1.0, minimum=0.05, maximum=9.0, unit="A",
            description="Motor current that marks floor contact in the first approach"),
    ArgSpec("fine_velocity", "float", 0.02, minimum=0.005, maximum=2.0, unit="rad/s",
            description="Backward leg speed of the second approach"),
    ArgSpec("fine_threshold", "float", 0.75, minimum=0.05, maximum=9.0, unit="A",
            description="Motor current that marks floor contact in the second approach"),
    ArgSpec("reference_angle", "float", THESIS_MAX_TAKE_OFF_RAD, minimum=math.radians(60.0),
            maximum=math.radians(150.0), unit="rad",
            description="Leg angle at floor contact with the chassis down (the maximum take-off angle)"),
    ArgSpec("back_off", "float", math.radians(20.0), minimum=math.radians(2.0), maximum=math.radians(90.0),
            unit="rad", description="How far the legs turn forwards off the floor between the approaches"),
    ArgSpec("recover_velocity", "float", 1.0, minimum=0.1, maximum=6.0, unit="rad/s",
            description="Leg speed of the back-off and of the move to stand-by"),
    ArgSpec("standby_angle", "float", math.pi, minimum=math.radians(120.0), maximum=math.radians(240.0), unit="rad",
            description="Where the legs end (the thesis' stand-by position, legs up)"),
    ArgSpec("approach_timeout", "float", 40.0, minimum=1.0, maximum=600.0, unit="s",
            description="Longest an approach may take before the mode gives up"),
]


def motor_currents(robot: ClheroRobot) -> tuple[float, ...]:
    """Motor currents [A] in the leg's sense: measured, or from the torque where none is measured."""
    state = robot.leg_state()
    if state.currents:
        return state.currents
    return tuple(torque / LEG_TORQUE_PER_AMPERE for torque in state.efforts)


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=ARGS, **robot_kwargs)
    tolerance = declare_in_position_tolerance(robot, SETTLING_TOLERANCE_DEG)
    publisher = robot.node.create_publisher(OffsetSetting, OFFSET_SETTING, 10)

    def approach(robot: ClheroRobot, velocity_arg: str, threshold_arg: str, next_state: int) -> None:
        velocity, threshold = -robot.arg(velocity_arg), robot.arg(threshold_arg)
        reference = robot.arg("reference_angle")
        robot.set_leg_velocity(ALL_LEGS, velocity)
        sent = robot.send_commands()
        waiting = set(ALL_LEGS)
        deadline: Optional[float] = None
        for _ in robot.state_loop(rate_hz=STATE_RATE_HZ):
            deadline = deadline or time.monotonic() + robot.arg("approach_timeout")
            if not sent:
                sent = robot.send_commands()
                continue
            currents = motor_currents(robot)
            touched = [leg for leg in sorted(waiting) if -currents[leg - 1] >= threshold]
            if touched:
                robot.set_leg_velocity(touched, 0.0)
                robot.send_commands()
                publisher.publish(OffsetSetting(leg_id=touched, actual_pos=[reference] * len(touched)))
                robot.node.get_logger().info(f"floor contact of legs {touched}: declared at {reference:.4f} rad")
                waiting -= set(touched)
            if not waiting:
                robot.transition(next_state)
            elif time.monotonic() > deadline:
                robot.set_leg_velocity(ALL_LEGS, 0.0)
                robot.send_commands()
                robot.node.get_logger().error(
                    f"offset configuration failed: legs {sorted(waiting)} did not reach {threshold:g} A within "
                    f"{robot.arg('approach_timeout'):g} s; every leg halted")
                robot.transition(FAILED)

    def back_off(robot: ClheroRobot) -> None:
        target = robot.arg("reference_angle") + robot.arg("back_off")
        move_and_wait(robot, {leg: (target, robot.arg("recover_velocity")) for leg in ALL_LEGS}, tolerance, FINE)

    def stand_by(robot: ClheroRobot) -> None:
        move_and_wait(robot, {leg: (robot.arg("standby_angle"), robot.arg("recover_velocity")) for leg in ALL_LEGS},
                      tolerance, next_state=None)

    def failed(robot: ClheroRobot) -> None:
        move_and_wait(robot, {}, tolerance, next_state=None)  # hold: the legs were halted when it gave up

    robot.attach_state(COARSE, lambda robot: approach(robot, "coarse_velocity", "coarse_threshold", BACK_OFF),
                       initial=True)
    robot.attach_state(BACK_OFF, back_off)
    robot.attach_state(FINE, lambda robot: approach(robot, "fine_velocity", "fine_threshold", STAND_BY))
    robot.attach_state(STAND_BY, stand_by)
    robot.attach_state(FAILED, failed)
    robot.buffer_commands(True)
    return robot
