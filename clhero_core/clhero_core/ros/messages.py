"""Conversions between the clhero messages and the core records (leg commands, stamps, leg states,
transforms)."""

from __future__ import annotations

import struct
from typing import Any, Optional

from builtin_interfaces.msg import Time as TimeMessage
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node

from clhero_msgs.msg import LegCommand, LegState
from clhero_msgs.srv import LegCommandRequest

from ..leg_commands import LegCommandSet
from ..robot_geometry import NUMBER_OF_LEGS
from .topics import LEGS_COMMAND

def command_request(command: LegCommandSet, pattern_name: str) -> LegCommandRequest.Request:
    """A leg_command_request from a pattern's command table."""
    return command.fill_message(LegCommandRequest.Request(gait_pattern_name=pattern_name))


def command_message(command: LegCommandSet, source_pattern: str, stamp: Any) -> LegCommand:
    """The legs_command message of a command table."""
    message = command.fill_message(LegCommand(source_pattern=source_pattern))
    message.header.stamp = stamp
    return message


def received_command(node: Node, message: LegCommand) -> Optional[LegCommandSet]:
    """An actuator interface's reading of a legs_command: the six-leg command, or None (and a
    throttled warning) when its arrays do not hold six values."""
    command = LegCommandSet.from_message(message)
    problem = command.size_problem()
    if problem:
        node.get_logger().warning(f"dropping a {LEGS_COMMAND}: {problem}", throttle_duration_sec=5.0)
        return None
    return command


def stamp_seconds(stamp: Any) -> float:
    """A builtin_interfaces/Time as seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def time_message(seconds: float) -> TimeMessage:
    """Seconds as a builtin_interfaces/Time (the inverse of stamp_seconds, to the nanosecond)."""
    nanoseconds = int(round(seconds * 1e9))
    return TimeMessage(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def stamp_ns(stamp: Any) -> int:
    """A builtin_interfaces/Time as integer nanoseconds (the stamps lockstep compares)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp_ns(stamp: Any, nanoseconds: int) -> None:
    """Set a builtin_interfaces/Time in place from integer nanoseconds (the inverse of stamp_ns)."""
    stamp.sec, stamp.nanosec = divmod(nanoseconds, 1_000_000_000)


def header_stamp_ns(raw: bytes) -> Optional[int]:
    """The header stamp [ns] of a serialised message whose first field is a std_msgs/Header.

    Read straight from the CDR bytes (4 bytes of encapsulation, then stamp.sec int32 and
    stamp.nanosec uint32), so a relay can thin a stream on the stamps without deserialising the
    messages it drops. None for a zero stamp (unstamped) or bytes too short to hold one.
    """
    if len(raw) < 12 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    seconds, nanoseconds = struct.unpack_from("<iI" if raw[1] == 1 else ">iI", raw, 4)
    stamp = seconds * 1_000_000_000 + nanoseconds
    return stamp if stamp > 0 else None


def transform_stamped(parent: str, child: str, translation: tuple[float, float, float],
                      rotation_wxyz: tuple[float, float, float, float], stamp: Any) -> TransformStamped:
    """One transform for /tf or /tf_static: child in parent, at a stamp (a Time message)."""
    message = TransformStamped()
    message.header.stamp = stamp
    message.header.frame_id, message.child_frame_id = parent, child
    offset, rotation = message.transform.translation, message.transform.rotation
    offset.x, offset.y, offset.z = (float(value) for value in translation)
    rotation.w, rotation.x, rotation.y, rotation.z = (float(value) for value in rotation_wxyz)
    return message


def has_six_legs(message: LegState) -> bool:
    """A LegState whose pos, vel and torq arrays all have one value per leg (current: six or none)."""
    return (len(message.pos) == len(message.vel) == len(message.torq) == NUMBER_OF_LEGS
            and len(message.current) in (0, NUMBER_OF_LEGS))


def message_class(type_name: str) -> type:
    """The Python class of a message type named `pkg/msg/Name` (or `pkg/Name`)."""
    import importlib

    parts = type_name.split("/")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != "msg"):
        raise ValueError(f"{type_name!r} is not a message type name (package/msg/Name)")
    return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[-1])
