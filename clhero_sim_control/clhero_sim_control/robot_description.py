"""The CLHeRo's robot description (URDF), generated from the compiled MuJoCo model.

The URDF is read off the model robot_model.py builds, body by body, so the two cannot drift: the
links are the model's bodies under `base_link` (each leg's hub on its hinge `leg_N`, a continuous
joint about +y, and the C on its compliance slide `leg_N_compliance`, a prismatic joint), with
their masses, inertias and the visual shapes MuJoCo draws (boxes, cylinders, spheres: the leg's
capsules are its collision model, its plates show it); the model's sites `imu` and `laser`
(thesis Fig. 10.1) become fixed frames, and `base_footprint` (REP 120) is fixed below
`base_link` where the floor is when the robot stands on uncompressed legs, two leg radii below
the hips. Joint names are those of `joint_states`, so robot_state_publisher (or the suite's
robot_frames where it is not installed) turns them into `/tf`.

`python -m clhero_sim_control.robot_description [--leg-shape c200]` prints it.
"""

from __future__ import annotations

import argparse
import math
from typing import Optional, Sequence
from xml.etree import ElementTree

import mujoco
import numpy as np

from clhero_core.angles import yaw_from_quaternion
from clhero_core.robot_geometry import MAX_LEG_VELOCITY, PEAK_LEG_TORQUE_NM

from .laser import LASER_SITE
from .robot_model import RobotModelParameters, load_model

ROOT_LINK = "base_link"
FOOTPRINT_LINK = "base_footprint"
#: The model's sites that are frames of the robot description (sensors).
SENSOR_SITES = ("imu", LASER_SITE)
#: URDF asks a prismatic joint for a speed limit; the compliance has none, and tf never reads it [m/s].
COMPLIANCE_SPEED_LIMIT_MPS = 10.0


def rpy_from_quaternion(quaternion: Sequence[float]) -> tuple[float, float, float]:
    """URDF's fixed-axis roll, pitch, yaw [rad] of a (w, x, y, z) unit quaternion."""
    w, x, y, z = quaternion
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch, yaw_from_quaternion(w, x, y, z)


def _numbers(values: Sequence[float]) -> str:
    return " ".join(f"{float(value):.9g}" for value in values)


def _origin(parent: ElementTree.Element, position: Sequence[float], quaternion: Sequence[float]) -> None:
    ElementTree.SubElement(parent, "origin", xyz=_numbers(position), rpy=_numbers(rpy_from_quaternion(quaternion)))


def _geometry(model: mujoco.MjModel, geom: int) -> Optional[ElementTree.Element]:
    """A geom's shape as URDF geometry, None for shapes URDF lacks (capsules, planes, fields)."""
    size, kind = model.geom_size[geom], model.geom_type[geom]
    shape = ElementTree.Element("geometry")
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        ElementTree.SubElement(shape, "box", size=_numbers(2.0 * size))
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        ElementTree.SubElement(shape, "cylinder", radius=_numbers(size[:1]), length=_numbers([2.0 * size[1]]))
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        ElementTree.SubElement(shape, "sphere", radius=_numbers(size[:1]))
    else:
        return None
    return shape


def _add_geoms(model: mujoco.MjModel, body: int, link: ElementTree.Element, materials: dict) -> None:
    """The body's drawn shapes as visuals (their colours collected in materials: name -> rgba) and
    those that collide as collisions too."""
    for geom in np.flatnonzero(model.geom_bodyid == body):
        shape = _geometry(model, geom)
        if shape is None:
            continue
        name = model.geom(geom).name
        visual = ElementTree.SubElement(link, "visual", name=name)
        _origin(visual, model.geom_pos[geom], model.geom_quat[geom])
        visual.append(shape)
        material = model.geom_matid[geom]
        colour = model.mat(material).name if material >= 0 else name
        materials.setdefault(colour, model.mat_rgba[material] if material >= 0 else model.geom_rgba[geom])
        ElementTree.SubElement(visual, "material", name=colour)
        if model.geom_contype[geom] or model.geom_conaffinity[geom]:
            collision = ElementTree.SubElement(link, "collision", name=name)
            _origin(collision, model.geom_pos[geom], model.geom_quat[geom])
            collision.append(_geometry(model, geom))


def _add_link(model: mujoco.MjModel, body: int, robot: ElementTree.Element, materials: dict) -> None:
    link = ElementTree.SubElement(robot, "link", name=model.body(body).name)
    inertial = ElementTree.SubElement(link, "inertial")
    _origin(inertial, model.body_ipos[body], model.body_iquat[body])
    ElementTree.SubElement(inertial, "mass", value=_numbers([model.body_mass[body]]))
    ixx, iyy, izz = model.body_inertia[body]
    ElementTree.SubElement(inertial, "inertia", ixx=_numbers([ixx]), ixy="0", ixz="0", iyy=_numbers([iyy]), iyz="0",
                           izz=_numbers([izz]))
    _add_geoms(model, body, link, materials)


def _add_joint(model: mujoco.MjModel, body: int, robot: ElementTree.Element) -> None:
    """The joint from a body's parent to it: its hinge (continuous), its slide (prismatic)."""
    if model.body_jntnum[body] != 1:
        raise ValueError(f"body {model.body(body).name} has {model.body_jntnum[body]} joints; the description "
                         "gives each link one")
    joint = model.body_jntadr[body]
    kind = model.jnt_type[joint]
    if kind == mujoco.mjtJoint.mjJNT_HINGE:
        element = ElementTree.SubElement(robot, "joint", name=model.joint(joint).name, type="continuous")
    elif kind == mujoco.mjtJoint.mjJNT_SLIDE:
        element = ElementTree.SubElement(robot, "joint", name=model.joint(joint).name, type="prismatic")
    else:
        raise ValueError(f"joint {model.joint(joint).name}: only hinges and slides have a URDF joint here")
    ElementTree.SubElement(element, "parent", link=model.body(model.body_parentid[body]).name)
    ElementTree.SubElement(element, "child", link=model.body(body).name)
    if np.any(model.jnt_pos[joint] != 0.0):  # URDF's joint axis passes through the child's origin
        raise ValueError(f"joint {model.joint(joint).name}: an axis off its body's origin has no URDF joint here")
    _origin(element, model.body_pos[body], model.body_quat[body])
    ElementTree.SubElement(element, "axis", xyz=_numbers(model.jnt_axis[joint]))
    if kind == mujoco.mjtJoint.mjJNT_HINGE:
        ElementTree.SubElement(element, "limit", effort=_numbers([PEAK_LEG_TORQUE_NM]),
                               velocity=_numbers([MAX_LEG_VELOCITY]))
    else:
        lower, upper = model.jnt_range[joint]
        stiffness = model.jnt_stiffness[joint]
        ElementTree.SubElement(element, "limit", lower=_numbers([lower]), upper=_numbers([upper]),
                               effort=_numbers([stiffness * max(abs(lower), abs(upper))]),
                               velocity=_numbers([COMPLIANCE_SPEED_LIMIT_MPS]))


def _add_fixed_frame(robot: ElementTree.Element, name: str, parent: str, position: Sequence[float],
                     quaternion: Sequence[float] = (1.0, 0.0, 0.0, 0.0)) -> None:
    ElementTree.SubElement(robot, "link", name=name)
    joint = ElementTree.SubElement(robot, "joint", name=f"{name}_joint", type="fixed")
    ElementTree.SubElement(joint, "parent", link=parent)
    ElementTree.SubElement(joint, "child", link=name)
    _origin(joint, position, quaternion)


def urdf_of_model(model: mujoco.MjModel, name: str, standing_height_m: float) -> str:
    """The URDF, named `name`, of the robot under the model's `base_link` body."""
    root = model.body(ROOT_LINK).id
    robot = ElementTree.Element("robot", name=name)
    robot.append(ElementTree.Comment(" Generated from the MuJoCo model by clhero_sim_control.robot_description. "))
    materials: dict = {}
    _add_link(model, root, robot, materials)
    _add_fixed_frame(robot, FOOTPRINT_LINK, ROOT_LINK, (0.0, 0.0, -standing_height_m))
    for site in SENSOR_SITES:
        index = model.site(site).id
        _add_fixed_frame(robot, site, model.body(model.site_bodyid[index]).name, model.site_pos[index],
                         model.site_quat[index])
    for body in range(root + 1, model.nbody):
        if model.body_rootid[body] != root:
            continue  # not the robot's (the test bench's belt)
        _add_link(model, body, robot, materials)
        _add_joint(model, body, robot)
    for position, (colour, rgba) in enumerate(sorted(materials.items()), start=1):  # after the comment
        material = ElementTree.Element("material", name=colour)
        ElementTree.SubElement(material, "color", rgba=" ".join(f"{float(value):.4g}" for value in rgba))
        robot.insert(position, material)
    ElementTree.indent(robot)
    return '<?xml version="1.0"?>\n' + ElementTree.tostring(robot, encoding="unicode") + "\n"


def robot_description(parameters: RobotModelParameters = RobotModelParameters()) -> str:
    """The URDF of the robot model with these parameters (leg variant, masses)."""
    return urdf_of_model(load_model(parameters), f"clhero_{parameters.shape.name}", 2.0 * parameters.shape.outer_radius_m)


def main(argv: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(description="Print the CLHeRo's URDF (generated from its MuJoCo model).")
    parser.add_argument("--leg-shape", default=RobotModelParameters.leg_shape, help="c160 or c200")
    print(robot_description(RobotModelParameters(leg_shape=parser.parse_args(argv).leg_shape)), end="")


if __name__ == "__main__":
    main()
