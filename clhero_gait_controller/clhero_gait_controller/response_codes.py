"""Answer codes of the clhero services, as Python enums for the ROS-free core.

They mirror the constants of the .srv files in clhero_msgs (a test checks that they agree), so
that the core can be used and tested without the generated interfaces.
"""

from enum import IntEnum


class ControlAnswer(IntEnum):
    """GaitPatternControl.srv answers."""

    SUCCESS = 0
    UNKNOWN_ORDER = 1
    NOT_REGISTERED = 2
    NOT_ACTIVE_PATTERN = 3
    COMMAND_INTERFACE_UNAVAILABLE = 4
    INVALID_ARGS_SYNTAX = 5
    UNKNOWN_ARG = 6
    INVALID_ARG_VALUE = 7
    ARG_OUT_OF_RANGE = 8
    UNKNOWN_STATE = 9
    INVALID_IN_CURRENT_STATE = 10
    CONSTRAINT_VIOLATED = 11
    OPERATOR_NOT_HEARD = 12


class CommandAnswer(IntEnum):
    """LegCommandRequest.srv answers."""

    ACCEPTED = 0
    NOT_ACTIVE_PATTERN = 1
    EMERGENCY_STOP = 2
    INVALID_COMMAND = 3


class RegisterAnswer(IntEnum):
    """RegisterGaitPattern.srv answers."""

    SUCCESS = 0
    DUPLICATE_NAME = 1
    INVALID_NAME = 2
    INVALID_DECLARATION = 3


class ChangeAnswer(IntEnum):
    """ChangeGaitPattern.srv answers."""

    SUCCESS = 0
    INVALID_NAME = 1


class Order:
    """The six orders of gait_pattern_control (PatternCommand.ORDER_*)."""

    START = "start"
    STOP = "stop"
    PAUSE = "pause"
    CONTINUE = "continue"
    UPDATE_ARGS = "update_args"
    FORCE_STATE = "force_state"
    ALL = (START, STOP, PAUSE, CONTINUE, UPDATE_ARGS, FORCE_STATE)
