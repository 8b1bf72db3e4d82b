import math

import pytest

from clhero_core.leg_commands import LegCommandSet
from clhero_gait_controller.response_codes import ChangeAnswer, CommandAnswer, ControlAnswer, Order, RegisterAnswer
from clhero_msgs.msg import PatternCommand
from clhero_msgs.srv import ChangeGaitPattern, GaitPatternControl, LegCommandRequest, RegisterGaitPattern
from clhero_sim_control.ideal_legs import IdealLegs


@pytest.mark.parametrize("enum, service", [
    (ControlAnswer, GaitPatternControl), (CommandAnswer, LegCommandRequest),
    (RegisterAnswer, RegisterGaitPattern), (ChangeAnswer, ChangeGaitPattern)])
def test_core_codes_match_the_srv_constants(enum, service):
    constants = {name: getattr(service.Response, name) for name in dir(service.Response)
                 if name.isupper() and isinstance(getattr(service.Response, name), int)}
    assert constants == {member.name: member.value for member in enum}


def test_orders_match_the_msg_constants():
    assert {getattr(PatternCommand, name) for name in dir(PatternCommand) if name.startswith("ORDER_")} \
        == set(Order.ALL)


def test_ideal_legs_honour_the_turning_sense_and_ignore_repeats():
    legs = IdealLegs()
    quarter = math.pi / 2
    backwards_to_quarter = LegCommandSet(pos=[quarter] * 6, vel=[-1.0] * 6, position_command=[True] * 6)
    legs.command(backwards_to_quarter)  # backwards: 270 deg of travel
    for _ in range(100):
        legs.step(0.01)  # 1 rad travelled
    assert legs.positions[0] == pytest.approx(2 * math.pi - 1.0)
    for _ in range(500):
        legs.step(0.01)
    assert legs.positions[0] == pytest.approx(quarter) and legs.velocities[0] == 0.0
    legs.command(backwards_to_quarter)  # the same command again: stays
    legs.step(0.5)
    assert legs.positions[0] == pytest.approx(quarter)
    legs.command(LegCommandSet(vel=[2.0] * 6))  # switch to velocity control
    legs.step(0.25)
    assert legs.positions[0] == pytest.approx(quarter + 0.5)


def test_header_stamps_are_read_from_the_cdr_bytes():
    from rclpy.serialization import serialize_message

    from clhero_core.ros.messages import header_stamp_ns
    from clhero_msgs.msg import LegState

    message = LegState(pos=[1.0] * 6, vel=[0.0] * 6, torq=[0.0] * 6)
    message.header.stamp.sec, message.header.stamp.nanosec = 1234, 567890123
    assert header_stamp_ns(serialize_message(message)) == 1234 * 10**9 + 567890123
    assert header_stamp_ns(serialize_message(LegState())) is None  # unstamped
    assert header_stamp_ns(b"\x00\x01\x00") is None
