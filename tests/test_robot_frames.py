"""The robot description (clhero_sim_control/robot_description.py) and its frames
(clhero_core/robot_frames.py): the URDF's links where MuJoCo has the bodies, at any leg angle and
compression, for both leg variants; base_footprint on the floor under the standing robot; the
frames node's input checks and its robot_state_publisher hand-over."""

from __future__ import annotations

import math
import random
from pathlib import Path
from xml.etree import ElementTree

import mujoco
import numpy as np
import pytest
from sensor_msgs.msg import JointState

from clhero_core.robot_frames import JointFrames, axis_angle, multiply, quaternion_from_rpy, rotate
from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M, LEG_IDS, LEG_SHAPES
from clhero_sim_control.robot_description import robot_description, rpy_from_quaternion, urdf_of_model
from clhero_sim_control.robot_frames import (NODE_NAME, installed_package, joint_positions,
                                             leg_shape_and_other_arguments, robot_state_publisher_command)
from clhero_sim_control.robot_model import RobotModelParameters, load_model
from clhero_sim_control.simulation import RobotSimulation
from clhero_sim_control.terrain import TreadmillWorld


def quaternions_equal(first, second, tolerance=1e-9) -> bool:
    """The same rotation (q and -q are)."""
    return min(np.abs(np.subtract(first, second)).max(), np.abs(np.add(first, second)).max()) < tolerance


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.3, -0.4, 2.5), (-1.2, 1.1, -0.7), (math.pi / 2, 0.0, 0.0)])
def test_rpy_and_quaternions_are_each_others_inverse(rpy):
    quaternion = quaternion_from_rpy(*rpy)
    assert rpy_from_quaternion(quaternion) == pytest.approx(rpy, abs=1e-9)
    # URDF's convention: Rz(yaw) Ry(pitch) Rx(roll), so a roll alone turns +y towards +z
    assert rotate(quaternion_from_rpy(math.pi / 2, 0.0, 0.0), (0.0, 1.0, 0.0)) == pytest.approx((0.0, 0.0, 1.0))
    assert rotate(quaternion_from_rpy(0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0)) == pytest.approx((0.0, 1.0, 0.0))


def test_quaternion_product_composes_rotations_in_order():
    yaw, pitch = axis_angle((0.0, 0.0, 1.0), math.pi / 2), axis_angle((0.0, 1.0, 0.0), math.pi / 2)
    # pitch first (x -> -z), then yaw (-z stays -z): the product yaw * pitch
    assert rotate(multiply(yaw, pitch), (1.0, 0.0, 0.0)) == pytest.approx((0.0, 0.0, -1.0))
    assert rotate(multiply(pitch, yaw), (1.0, 0.0, 0.0)) == pytest.approx((0.0, 1.0, 0.0))


def test_the_description_has_the_robots_links_and_joints():
    urdf = ElementTree.fromstring(robot_description())
    links = {link.get("name") for link in urdf.findall("link")}
    assert {"base_link", "base_footprint", "imu", "laser"} <= links
    assert {f"leg_{leg}_hub" for leg in LEG_IDS} | {f"leg_{leg}" for leg in LEG_IDS} <= links
    joints = {joint.get("name"): joint for joint in urdf.findall("joint")}
    for leg in LEG_IDS:
        hinge, slide = joints[f"leg_{leg}"], joints[f"leg_{leg}_compliance"]
        assert hinge.get("type") == "continuous" and hinge.find("axis").get("xyz") == "0 1 0"
        assert slide.get("type") == "prismatic"
        limit = slide.find("limit")
        assert (float(limit.get("lower")), float(limit.get("upper"))) == RobotModelParameters().leg_compliance_range_m
    # every link but the root is some joint's child, once: a tree, as tf needs
    children = [joint.find("child").get("link") for joint in joints.values()]
    assert sorted(children) == sorted(links - {"base_link"})
    assert float(urdf.find("link[@name='base_link']/inertial/mass").get("value")) == RobotModelParameters().chassis_mass_kg


@pytest.mark.parametrize("leg_shape", sorted(LEG_SHAPES))
def test_the_descriptions_frames_are_where_mujoco_has_the_bodies(leg_shape):
    parameters = RobotModelParameters(leg_shape=leg_shape)
    model = load_model(parameters)
    data = mujoco.MjData(model)
    frames = JointFrames(robot_description(parameters))
    generator = random.Random(7)
    for _ in range(5):
        positions = {}
        for leg in LEG_IDS:
            positions[f"leg_{leg}"] = generator.uniform(-7.0, 7.0)
            positions[f"leg_{leg}_compliance"] = generator.uniform(-0.02, 0.04)
            data.qpos[model.joint(f"leg_{leg}").qposadr[0]] = positions[f"leg_{leg}"]
            data.qpos[model.joint(f"leg_{leg}_compliance").qposadr[0]] = positions[f"leg_{leg}_compliance"]
        data.qpos[:7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # the base at the origin: world = base_link
        mujoco.mj_kinematics(model, data)
        poses = frames.world_poses(positions, "base_link")
        for body in range(1, model.nbody):
            position, rotation = poses[model.body(body).name]
            assert position == pytest.approx(data.xpos[body].tolist(), abs=1e-9), model.body(body).name
            assert quaternions_equal(rotation, data.xquat[body]), model.body(body).name
        for site in ("imu", "laser"):
            assert poses[site][0] == pytest.approx(data.site_xpos[model.site(site).id].tolist(), abs=1e-9)
    assert poses["laser"][0] == pytest.approx(LASER_MOUNT_POSITION_M)


def test_base_footprint_is_on_the_floor_under_the_standing_robot():
    simulation = RobotSimulation(initial_pose="standing")
    simulation.step(500)  # settled on its legs
    frames = JointFrames(robot_description())
    footprint = frames.world_poses({}, "base_link")["base_footprint"][0]
    base_height = simulation.base_state().position[2]
    assert base_height + footprint[2] == pytest.approx(0.0, abs=0.01)  # the legs' compression under its weight
    assert footprint[:2] == (0.0, 0.0)


def test_a_joint_states_message_with_disagreeing_arrays_or_non_finite_positions_is_refused():
    assert joint_positions(JointState(name=["leg_1", "leg_2"], position=[0.1, 0.2])) == {"leg_1": 0.1, "leg_2": 0.2}
    with pytest.raises(ValueError, match="2 names but 1 positions"):
        joint_positions(JointState(name=["leg_1", "leg_2"], position=[0.1]))
    with pytest.raises(ValueError, match="leg_2"):
        joint_positions(JointState(name=["leg_1", "leg_2"], position=[0.1, math.nan]))


def test_only_the_joints_given_move_and_fixed_frames_are_static():
    frames = JointFrames(robot_description())
    moved = frames.moving_transforms({"leg_3": math.pi / 2})
    assert [(transform.parent, transform.child) for transform in moved] == [("base_link", "leg_3_hub")]
    assert quaternions_equal(moved[0].rotation, axis_angle((0.0, 1.0, 0.0), math.pi / 2))
    static = {(transform.parent, transform.child) for transform in frames.static_transforms()}
    assert static == {("base_link", "base_footprint"), ("base_link", "imu"), ("base_link", "laser")}


def test_a_description_that_is_not_a_urdf_is_refused_with_the_reason():
    with pytest.raises(ValueError, match="not XML"):
        JointFrames("<robot")
    with pytest.raises(ValueError, match="floating"):
        JointFrames('<robot name="r"><joint name="j" type="floating"><parent link="a"/><child link="b"/></joint>'
                    '</robot>')


def test_where_robot_state_publisher_is_installed_it_publishes_the_suites_description(tmp_path, monkeypatch):
    index = tmp_path / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "elsewhere"))
    assert installed_package("robot_state_publisher") is None
    (index / "robot_state_publisher").write_text("")
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path / 'elsewhere'}:{tmp_path}")
    assert installed_package("robot_state_publisher") == tmp_path
    command = robot_state_publisher_command(tmp_path, Path("/tmp/description.yaml"), ["-p", "use_sim_time:=true"])
    assert command == [str(tmp_path / "lib/robot_state_publisher/robot_state_publisher"), "--ros-args", "-r",
                       f"__node:={NODE_NAME}", "--params-file", "/tmp/description.yaml", "-p", "use_sim_time:=true"]


def test_the_leg_shape_is_read_from_parameter_files_and_values_the_later_winning(tmp_path):
    settings = tmp_path / "frames.yaml"
    settings.write_text(f"{NODE_NAME}:\n  ros__parameters:\n    leg_shape: c200\n")
    assert leg_shape_and_other_arguments([]) == ("c160", [])
    assert leg_shape_and_other_arguments(["--params-file", str(settings)]) == ("c200", ["--params-file", str(settings)])
    shape, others = leg_shape_and_other_arguments(["--params-file", str(settings), "-p", "leg_shape:=c160",
                                                   "-p", "use_sim_time:=true"])
    assert shape == "c160" and others == ["--params-file", str(settings), "-p", "use_sim_time:=true"]


def test_a_moving_joint_turns_about_its_axis_in_its_own_frame():
    """URDF: the axis is in the joint's frame, after its origin's rotation."""
    frames = JointFrames('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
                         '<parent link="a"/><child link="b"/><origin xyz="1 0 0" rpy="0 0 1.5707963267948966"/>'
                         '<axis xyz="1 0 0"/></joint></robot>')
    transform = frames.moving_transforms({"j": math.pi / 2})[0]
    assert transform.translation == (1.0, 0.0, 0.0)
    # origin yaw 90 deg, then 90 deg about the joint's own x: the child's y axis points up
    assert rotate(transform.rotation, (0.0, 1.0, 0.0)) == pytest.approx((0.0, 0.0, 1.0))


def test_an_origin_that_is_not_three_numbers_is_refused():
    with pytest.raises(ValueError, match="three numbers"):
        JointFrames('<robot name="r"><joint name="j" type="fixed"><parent link="a"/><child link="b"/>'
                    '<origin xyz="1 2"/></joint></robot>')


def test_the_description_holds_the_robot_only_not_the_world_it_stands_in():
    parameters = RobotModelParameters()
    urdf = urdf_of_model(load_model(parameters, TreadmillWorld()), "clhero_c160", 0.16)
    assert "belt" not in {link.get("name") for link in ElementTree.fromstring(urdf).findall("link")}
    assert urdf == robot_description(parameters)  # the same robot as on the flat floor
