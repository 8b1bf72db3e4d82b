"""The C-leg geometry, the contact limits of the thesis, and the generated MJCF model."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import pytest

from clhero_core.leg_geometry import (contact_window, cycloid_average_speed, cycloid_half_step,
    geometric_half_step, lowest_point_depth, rolls_on_arc)
from clhero_core.robot_geometry import (CHASSIS_WIDTH_M, HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, HIP_POSITIONS_M,
    LEG_SHAPES, THESIS_MAX_TAKE_OFF_RAD, THESIS_MIN_LANDING_RAD)
from clhero_sim_control.robot_model import RobotModelParameters, build_mjcf, load_model, shipped_models

MODELS = Path(__file__).resolve().parents[1] / "models"
C160 = LEG_SHAPES["c160"]


def test_take_off_limit_is_the_thesis_one_and_the_window_lies_inside_the_thesis_window():
    window = contact_window(C160)
    assert math.degrees(window.max_take_off) == pytest.approx(103.7287, abs=0.02)
    # The landing side is reached on the tip, later than the thesis bound: contact is possible only
    # inside [241.954, 360) on that side, so the odometry filter of eq. 8.17 never drops a leg on the ground.
    assert THESIS_MIN_LANDING_RAD < window.min_landing < 2 * math.pi
    for degrees in range(0, 360):
        if window.contains(math.radians(degrees)):
            assert degrees <= math.degrees(THESIS_MAX_TAKE_OFF_RAD) or degrees >= math.degrees(THESIS_MIN_LANDING_RAD)


def test_rolling_and_tip_contact_regions():
    assert rolls_on_arc(C160, 0.0) and rolls_on_arc(C160, math.radians(100)) and rolls_on_arc(C160, math.radians(-29))
    assert not rolls_on_arc(C160, math.radians(-35))
    assert lowest_point_depth(C160, 0.0) == pytest.approx(0.160)
    assert lowest_point_depth(C160, math.radians(60)) == pytest.approx(0.080 * 1.5)
    # on the tip the hip is lower than a full circle would put it
    assert lowest_point_depth(C160, math.radians(-60)) < 0.080 * 1.5


def test_predictions_eq_9_13():
    # eq. 9.13 worked by hand: 0.1638 m per half-step, 0.156 m/s at 60 deg, 1 rad/s, R 80 mm
    assert cycloid_half_step(0.080, math.radians(60)) == pytest.approx(0.1638, abs=2e-4)
    speed = cycloid_average_speed(0.080, 1.0, math.radians(30), math.radians(330))
    assert speed == pytest.approx(0.1564, abs=2e-4)
    # within the rolling region the geometric prediction is the cycloid one; beyond it the tip lowers it
    assert geometric_half_step(C160, math.radians(60)) == pytest.approx(cycloid_half_step(0.08, math.radians(60)),
                                                                        rel=1e-6)
    assert geometric_half_step(C160, math.radians(100)) < cycloid_half_step(0.08, math.radians(100))


def test_legs_of_one_side_do_not_overlap_sideways_and_sit_outside_the_chassis():
    half_width = 0.5 * C160.width_m
    corner, middle = abs(HIP_POSITIONS_M[1][1]), abs(HIP_POSITIONS_M[3][1])
    assert corner + half_width < middle - half_width
    assert corner - half_width > 0.5 * CHASSIS_WIDTH_M


def _leg_floor_distance(model, data, leg: int, angle: float) -> float:
    """Signed distance of leg 1's collision geoms to the floor, chassis resting on the floor."""
    data.qpos[:] = 0.0
    data.qpos[2], data.qpos[3] = HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, 1.0
    data.qpos[model.joint(f"leg_{leg}").qposadr[0]] = angle
    mujoco.mj_kinematics(model, data)
    floor = model.geom("floor").id
    body = model.body(f"leg_{leg}").id
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g]]
    return min(mujoco.mj_geomDistance(model, data, g, floor, 1.0, None) for g in geoms)


@pytest.mark.parametrize("leg_shape", sorted(LEG_SHAPES))
def test_the_mjcf_legs_reach_the_floor_exactly_inside_the_contact_window(leg_shape):
    model = load_model(RobotModelParameters(leg_shape=leg_shape))
    data = mujoco.MjData(model)
    window = contact_window(LEG_SHAPES[leg_shape])
    margin = math.radians(0.6)  # the capsule polygon follows the circle within 0.3 mm
    for degrees in range(0, 360, 2):
        angle = math.radians(degrees)
        distance = _leg_floor_distance(model, data, 1, angle)
        inside = window.contains(angle - margin) and window.contains(angle + margin)
        outside = not window.contains(angle - margin) and not window.contains(angle + margin)
        if inside:
            assert distance < 0.0, f"{leg_shape}: leg at {degrees} deg should reach the floor"
        elif outside:
            assert distance > 0.0, f"{leg_shape}: leg at {degrees} deg should not reach the floor"
    if leg_shape == "c160":
        take_off = window.max_take_off
        assert _leg_floor_distance(model, data, 1, take_off - margin) < 0.0 < _leg_floor_distance(
            model, data, 1, take_off + margin)


def test_model_masses_inertia_and_compliance():
    model = load_model()
    assert model.body("base_link").mass[0] == pytest.approx(5.771)
    assert list(model.body("base_link").inertia) == pytest.approx([0.179573933, 0.345391033, 0.504941769])
    assert model.body("leg_1").mass[0] == pytest.approx(0.062)
    assert model.body("leg_1").mass[0] + model.body("leg_1_hub").mass[0] == pytest.approx(0.067)
    assert model.jnt_stiffness[model.joint("leg_1_compliance").id] == pytest.approx(8166.0)
    assert model.geom("floor").friction[0] == pytest.approx(0.9)
    heavy = load_model(RobotModelParameters(leg_shape="c200"))
    assert heavy.body("leg_6").mass[0] == pytest.approx(0.096)
    # odd legs on the left (+y), as in robot_geometry
    assert model.body("leg_5_hub").pos[1] > 0 > model.body("leg_6_hub").pos[1]


@pytest.mark.parametrize("name", sorted(shipped_models()))
def test_the_model_files_are_the_generator_output(name):
    path = MODELS / name
    assert path.read_text() == shipped_models()[name], (
        "models/ is stale: python -m clhero_sim_control.robot_model --write models")
    mujoco.MjModel.from_xml_path(str(path))


def test_every_shipped_model_file_is_listed():
    on_disk = {str(path.relative_to(MODELS)) for path in MODELS.rglob("*.xml")}
    assert on_disk == set(shipped_models())


def test_bad_model_parameters_are_refused():
    with pytest.raises(ValueError, match="unknown leg shape"):
        build_mjcf(RobotModelParameters(leg_shape="c999"))
    with pytest.raises(ValueError, match="rows"):
        build_mjcf(RobotModelParameters(leg_contact_rows=3))
