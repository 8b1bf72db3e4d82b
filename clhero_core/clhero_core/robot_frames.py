"""The robot's frames from its URDF and joint positions: what robot_state_publisher computes.

The joints of a URDF are read once (JointFrames): each fixed joint is one static transform
(/tf_static), each moving one (continuous, revolute, prismatic) a transform that depends on its
joint position (/tf): the joint's origin, then the rotation about (or the translation along) its
axis by the position. Transforms are (parent, child, translation [m], rotation as a (w, x, y, z)
quaternion). Plain Python: the ROS shell is clhero_sim_control/robot_frames.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping
from xml.etree import ElementTree

Vector = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]
MOVING_JOINT_TYPES = ("continuous", "revolute", "prismatic")


@dataclass(frozen=True)
class Transform:
    parent: str
    child: str
    translation: Vector
    rotation: Quaternion


@dataclass(frozen=True)
class JointFrame:
    name: str
    kind: str
    parent: str
    child: str
    origin_translation: Vector
    origin_rotation: Quaternion
    axis: Vector

    def at(self, position: float = 0.0) -> Transform:
        """The parent -> child transform with the joint at `position` [rad or m]."""
        if self.kind == "prismatic":
            shift = rotate(self.origin_rotation, tuple(position * component for component in self.axis))
            translation = tuple(a + b for a, b in zip(self.origin_translation, shift))
            return Transform(self.parent, self.child, translation, self.origin_rotation)
        if self.kind == "fixed":
            return Transform(self.parent, self.child, self.origin_translation, self.origin_rotation)
        return Transform(self.parent, self.child, self.origin_translation,
                         multiply(self.origin_rotation, axis_angle(self.axis, position)))


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> Quaternion:
    """URDF's fixed-axis roll, pitch, yaw as a (w, x, y, z) quaternion: Rz(yaw) Ry(pitch) Rx(roll)."""
    return multiply(multiply(axis_angle((0.0, 0.0, 1.0), yaw), axis_angle((0.0, 1.0, 0.0), pitch)),
                    axis_angle((1.0, 0.0, 0.0), roll))


def axis_angle(axis: Vector, angle: float) -> Quaternion:
    norm = math.sqrt(sum(component * component for component in axis))
    if norm == 0.0:
        raise ValueError("a joint axis must not be zero")
    half = 0.5 * angle
    scale = math.sin(half) / norm
    return (math.cos(half), axis[0] * scale, axis[1] * scale, axis[2] * scale)


def multiply(first: Quaternion, second: Quaternion) -> Quaternion:
    """The rotation `second` then `first` (Hamilton product first * second)."""
    w1, x1, y1, z1 = first
    w2, x2, y2, z2 = second
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def rotate(rotation: Quaternion, vector: Vector) -> Vector:
    w, x, y, z = multiply(multiply(rotation, (0.0, *vector)), (rotation[0], -rotation[1], -rotation[2], -rotation[3]))
    return (x, y, z)


def _triple(element, attribute: str, default: str) -> Vector:
    text = element.get(attribute, default) if element is not None else default
    values = tuple(float(value) for value in text.split())
    if len(values) != 3:
        raise ValueError(f"{attribute}={text!r}: three numbers expected")
    return values


class JointFrames:
    """Every joint of a URDF, fixed and moving."""

    def __init__(self, urdf: str) -> None:
        try:
            robot = ElementTree.fromstring(urdf)
        except ElementTree.ParseError as error:
            raise ValueError(f"the robot description is not XML: {error}") from None
        self.robot_name = robot.get("name", "")
        self.joints: list[JointFrame] = []
        for joint in robot.findall("joint"):
            kind = joint.get("type", "")
            if kind not in MOVING_JOINT_TYPES + ("fixed",):
                raise ValueError(f"joint {joint.get('name')!r}: type {kind!r} is not one this description handles")
            origin = joint.find("origin")
            self.joints.append(JointFrame(
                name=joint.get("name", ""), kind=kind, parent=joint.find("parent").get("link"),
                child=joint.find("child").get("link"), origin_translation=_triple(origin, "xyz", "0 0 0"),
                origin_rotation=quaternion_from_rpy(*_triple(origin, "rpy", "0 0 0")),
                axis=_triple(joint.find("axis"), "xyz", "1 0 0")))
        self.links = [link.get("name") for link in robot.findall("link")]

    @property
    def moving_joint_names(self) -> list[str]:
        return [joint.name for joint in self.joints if joint.kind in MOVING_JOINT_TYPES]

    def static_transforms(self) -> list[Transform]:
        return [joint.at() for joint in self.joints if joint.kind == "fixed"]

    def moving_transforms(self, positions: Mapping[str, float]) -> list[Transform]:
        """The moving joints' transforms for the positions given (joints not given are left out)."""
        return [joint.at(positions[joint.name]) for joint in self.joints
                if joint.kind in MOVING_JOINT_TYPES and joint.name in positions]

    def world_poses(self, positions: Mapping[str, float], root: str) -> dict[str, tuple[Vector, Quaternion]]:
        """Every link's pose in the root link's frame (forward kinematics; joints not given at 0)."""
        children: dict[str, list[JointFrame]] = {}
        for joint in self.joints:
            children.setdefault(joint.parent, []).append(joint)
        poses = {root: ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))}
        pending: list[str] = [root]
        while pending:
            parent = pending.pop()
            origin, rotation = poses[parent]
            for joint in children.get(parent, []):
                transform = joint.at(positions.get(joint.name, 0.0))
                offset = rotate(rotation, transform.translation)
                poses[joint.child] = (tuple(a + b for a, b in zip(origin, offset)),
                                      multiply(rotation, transform.rotation))
                pending.append(joint.child)
        return poses
