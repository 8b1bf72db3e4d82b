"""Leg odometry maths without ROS: contact selection, leg speeds, least squares, integration,
bad input, the accuracy measures, and the node's defaults against the geometry module."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from clhero_core.leg_geometry import ContactWindow, contact_window, lowest_point_depth
from clhero_core.robot_geometry import HIP_POSITIONS_M, LEG_SHAPES, TRIPOD_1, TRIPOD_2
from clhero_odom.accuracy import path_length, trajectory_error, unwrapped_yaw_change
from clhero_odom.dead_reckoning import (DROP_NOT_FINITE, DROP_NOT_LATER, DROP_WRONG_SIZE, GAP_BRIDGED,
    LegOdometry, Pose2D, fuse_yaw_rates)
from clhero_odom.leg_odometry import ArcMethod, BodyVelocity, ThesisMethod, rigid_body_rows, solve_twist, stance_loads

C160 = LEG_SHAPES["c160"]
WINDOW = contact_window(C160)
CONFIG = yaml.safe_load((Path(__file__).resolve().parents[1] / "clhero_odom" / "config" /
                         "clhero_odom.yaml").read_text())["legs_odometry"]["ros__parameters"]


def tripod_angles(on_ground: float, in_air: float, ground=TRIPOD_1) -> list[float]:
    return [on_ground if leg in ground else in_air for leg in range(1, 7)]


# ----------------------------------------------------------------- thesis method
def test_the_thesis_keeps_the_three_candidates_nearest_vertical():
    method = ThesisMethod(WINDOW, 0.080)
    # Candidates: legs 1 (0), 2 (1.7 rad), 3 (0.3), 5 (6.0); leg 2 scores lowest and is dropped.
    assert method.contact_legs([0.0, 1.7, 0.3, math.pi, 6.0, math.pi]) == [0, 2, 4]
    assert method.contact_legs([0.0, math.pi, 0.3, math.pi, math.pi, math.pi]) == []  # eq. 8.18


def test_the_thesis_leg_speed_is_the_cycloid_on_the_effective_radius():
    method = ThesisMethod(WINDOW, 0.080, 0.9125)
    assert method.leg_speed(0.0, 1.0) == pytest.approx(2 * 0.073)
    assert method.leg_speed(math.pi / 2, 2.0) == pytest.approx(2 * 0.073)
    assert method.leg_speed(0.0, -1.0) == pytest.approx(-2 * 0.073)


def test_fewer_than_three_legs_that_can_touch_means_at_rest():
    for method in (ThesisMethod(WINDOW, 0.080), ArcMethod(WINDOW, C160)):
        angles = [0.0, 0.0, math.pi, math.pi, math.pi, math.pi]
        velocity = method.estimate(0.0, angles, [5.0] * 6)
        assert (velocity.vx, velocity.vy, velocity.wz, velocity.supported) == (0.0, 0.0, 0.0, False)
        assert velocity.contact_weights == (0.0,) * 6 and velocity.residual_m_per_s == 0.0  # no leg, no slip


# ----------------------------------------------------------------- least squares
def test_a_tripod_rolling_forward_gives_forward_speed_only():
    rows = rigid_body_rows()
    weights = [1.0 if leg in TRIPOD_1 else 0.0 for leg in range(1, 7)]
    speeds = [0.15 if leg in TRIPOD_1 else 9.0 for leg in range(1, 7)]  # the aerial legs' speeds must not count
    twist, residual = solve_twist(rows, speeds, weights)
    assert twist == pytest.approx([0.15, 0.0, 0.0], abs=1e-12)
    assert residual == pytest.approx(0.0, abs=1e-12)


def test_the_middle_legs_turning_opposite_ways_give_the_yaw_rate_and_its_sense():
    rows = rigid_body_rows()
    yaw_rate = 0.5  # counter-clockwise: the left leg 3 (+y) runs backwards, the right leg 4 forwards
    speeds = [0.0, 0.0, -HIP_POSITIONS_M[3][1] * yaw_rate, -HIP_POSITIONS_M[4][1] * yaw_rate, 0.0, 0.0]
    twist, _ = solve_twist(rows, speeds, [0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
    assert twist == pytest.approx([0.0, 0.0, yaw_rate], abs=1e-12)
    swapped, _ = solve_twist(rows, [speeds[0], speeds[1], speeds[3], speeds[2], 0.0, 0.0], [0, 0, 1, 1, 0, 0])
    assert swapped[2] == pytest.approx(-yaw_rate)


def test_lighter_sideways_rows_let_a_turn_skid():
    """Turning in place on a tripod: the front and rear legs' no-skid rows pull the yaw rate down."""
    rows = rigid_body_rows()
    weights = [1.0 if leg in TRIPOD_1 else 0.0 for leg in range(1, 7)]
    speeds = [-HIP_POSITIONS_M[leg][1] * 0.5 for leg in range(1, 7)]
    rigid, _ = solve_twist(rows, speeds, weights, 1.0)
    skidding, _ = solve_twist(rows, speeds, weights, 0.0)
    assert skidding[2] == pytest.approx(0.5)
    assert 0.0 < rigid[2] < skidding[2]


# ----------------------------------------------------------------- arc method
def test_stance_loads_share_the_weight_among_the_deepest_legs():
    loads = stance_loads([0.16, 0.16, 0.16, None, 0.10, None], stiffness=1000.0, weight=30.0)
    assert loads == pytest.approx([10.0, 10.0, 10.0, 0.0, 0.0, 0.0])
    # A fourth leg 5 mm higher: the floor settles at 151.25 mm and it carries 3.75 N.
    loads = stance_loads([0.16, 0.16, 0.16, 0.155, None, None], stiffness=1000.0, weight=30.0)
    assert loads == pytest.approx([8.75, 8.75, 8.75, 3.75, 0.0, 0.0])
    assert sum(loads) == pytest.approx(30.0)


def test_the_arc_method_rolls_on_the_compressed_leg():
    method = ArcMethod(WINDOW, C160, leg_stiffness_n_per_m=8000.0, supported_weight_n=60.0)
    velocity = method.estimate(0.0, tripod_angles(0.0, math.pi), [1.0] * 6)
    compression = 20.0 / 8000.0  # a third of the weight on each stance leg
    assert velocity.vx == pytest.approx(2 * C160.outer_radius_m - compression)
    assert (velocity.vy, velocity.wz) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert [round(share, 6) for share in velocity.contact_weights] == \
        [round(1 / 3, 6) if leg in TRIPOD_1 else 0.0 for leg in range(1, 7)]


def test_on_its_tip_the_leg_pivots_at_the_tip_depth_not_on_the_cycloid():
    method = ArcMethod(WINDOW, C160, supported_weight_n=1e-9)
    angle = math.radians(290.0)  # the model's leg touches on its tip there
    assert method.leg_speed(angle, 1.0) == pytest.approx(lowest_point_depth(C160, angle))
    assert abs(method.leg_speed(angle, 1.0) - C160.outer_radius_m * (1 + math.cos(angle))) > 0.005


def test_a_landing_tripod_takes_the_load_with_the_touch_down_time_constant():
    """The landing tripod arrives deeper and still turning fast: lagged, it hardly counts at first."""
    lagged, instant = ArcMethod(WINDOW, C160), ArcMethod(WINDOW, C160, touch_down_time_constant_s=0.0)
    before = tripod_angles(math.radians(16.0), math.radians(300.0))
    after = tripod_angles(math.radians(16.0), math.radians(347.0))  # tripod 2 now 1 mm deeper
    rates = [0.0 if leg in TRIPOD_1 else 2.0 for leg in range(1, 7)]
    for method in (lagged, instant):
        method.estimate(0.0, before, rates)
    slow = lagged.estimate(0.01, after, rates)
    fast = instant.estimate(0.01, after, rates)
    assert fast.vx > 0.15  # the landing legs' 2 rad/s taken as the body's motion
    assert 0.0 < slow.vx < 0.5 * fast.vx
    lagged.reset()
    assert lagged.estimate(0.02, after, rates).vx == pytest.approx(fast.vx)  # nothing to lag after a reset


def test_standing_still_estimates_no_motion():
    for method in (ThesisMethod(WINDOW, 0.080), ArcMethod(WINDOW, C160)):
        velocity = method.estimate(0.0, [0.0] * 6, [0.0] * 6)
        assert (velocity.vx, velocity.vy, velocity.wz) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
        assert velocity.supported


# ----------------------------------------------------------------- dead reckoning
class ConstantTwist:
    """A velocity method that always answers the same twist."""

    name = "constant"

    def __init__(self, vx: float, wz: float, residual: float = 0.0) -> None:
        self.velocity = BodyVelocity(vx, 0.0, wz, (1.0,) * 6, residual, True)

    def estimate(self, stamp_s, positions, velocities) -> BodyVelocity:
        return self.velocity

    def reset(self) -> None:
        pass


def integrate(odometry: LegOdometry, duration: float, rate: float = 100.0, start: float = 0.0) -> None:
    for step in range(int(round(duration * rate)) + 1):
        odometry.update(start + step / rate, [0.0] * 6, [0.0] * 6)


def test_integration_of_a_straight_line_and_of_a_circle():
    straight = LegOdometry(ConstantTwist(0.2, 0.0))
    integrate(straight, 2.0)
    assert (straight.pose.x, straight.pose.y, straight.pose.yaw) == pytest.approx((0.4, 0.0, 0.0), abs=1e-9)
    speed, yaw_rate, duration = 0.1, 0.5, 2.0
    circle = LegOdometry(ConstantTwist(speed, yaw_rate))
    integrate(circle, duration)
    radius, turned = speed / yaw_rate, yaw_rate * duration
    assert circle.pose.yaw == pytest.approx(turned, abs=1e-9)
    assert circle.pose.x == pytest.approx(radius * math.sin(turned), abs=1e-5)  # trapezoid rule, 10 ms steps
    assert circle.pose.y == pytest.approx(radius * (1 - math.cos(turned)), abs=1e-5)
    assert circle.distance_m == pytest.approx(speed * duration, rel=1e-4)


def test_a_reset_puts_the_pose_where_it_is_told_and_motion_follows_that_heading():
    odometry = LegOdometry(ConstantTwist(0.1, 0.0))
    integrate(odometry, 1.0)
    odometry.reset(Pose2D(1.0, 2.0, math.pi / 2))
    assert (odometry.pose, odometry.position_variance) == (Pose2D(1.0, 2.0, math.pi / 2), 0.0)
    integrate(odometry, 1.0, start=5.0)
    assert (odometry.pose.x, odometry.pose.y) == pytest.approx((1.0, 2.1), abs=1e-9)


@pytest.mark.parametrize("positions, velocities, stamp, reason", [
    ([0.0] * 5, [0.0] * 6, 2.0, DROP_WRONG_SIZE),
    ([0.0] * 6, [0.0] * 7, 2.0, DROP_WRONG_SIZE),
    ([0.0] * 5 + [math.nan], [0.0] * 6, 2.0, DROP_NOT_FINITE),
    ([0.0] * 6, [math.inf] + [0.0] * 5, 2.0, DROP_NOT_FINITE),
    ([0.0] * 6, [0.0] * 6, math.nan, DROP_NOT_FINITE),
    ([0.0] * 6, [0.0] * 6, 1.0, DROP_NOT_LATER),  # a duplicate
    ([0.0] * 6, [0.0] * 6, 0.5, DROP_NOT_LATER),  # time going backwards
])
def test_bad_leg_states_are_dropped_counted_and_move_nothing(positions, velocities, stamp, reason):
    odometry = LegOdometry(ConstantTwist(0.1, 0.2))
    integrate(odometry, 1.0)
    before = (odometry.pose, odometry.position_variance, odometry.accepted)
    assert odometry.update(stamp, positions, velocities) is None
    assert odometry.dropped[reason] == 1 and sum(odometry.dropped.values()) == 1
    assert (odometry.pose, odometry.position_variance, odometry.accepted) == before
    integrate(odometry, 0.1, start=1.01)  # and it goes on from there
    assert odometry.pose.x > before[0].x


def test_a_gap_in_the_leg_states_is_bridged_not_integrated():
    odometry = LegOdometry(ConstantTwist(0.1, 0.0), max_time_step_s=0.1)
    integrate(odometry, 1.0)
    x_before = odometry.pose.x
    odometry.update(3.0, [0.0] * 6, [0.0] * 6)  # two seconds of silence
    assert odometry.pose.x == x_before and odometry.dropped[GAP_BRIDGED] == 1
    odometry.update(3.01, [0.0] * 6, [0.0] * 6)
    assert odometry.pose.x == pytest.approx(x_before + 0.001)


def test_the_uncertainty_grows_with_distance_and_faster_when_the_legs_disagree():
    still, walking, slipping = (LegOdometry(ConstantTwist(0.0, 0.0)), LegOdometry(ConstantTwist(0.1, 0.0)),
                                LegOdometry(ConstantTwist(0.1, 0.0, residual=0.05)))
    for odometry in (still, walking, slipping):
        integrate(odometry, 1.0)
    assert still.position_variance == 0.0 and still.yaw_variance == 0.0
    assert walking.position_variance == pytest.approx(walking.uncertainty.position_variance_per_m * 0.1)
    assert slipping.position_variance > 2 * walking.position_variance
    assert slipping.latest.linear_velocity_variance > walking.latest.linear_velocity_variance


def test_a_fresh_gyro_is_fused_by_inverse_variance_and_a_stale_one_is_not():
    assert fuse_yaw_rates(0.0, 1.0, 1.0, 1.0) == pytest.approx((0.5, 0.5))
    assert fuse_yaw_rates(0.0, 1.0, 1.0, 1e-6)[0] == pytest.approx(1.0, abs=1e-5)
    odometry = LegOdometry(ConstantTwist(0.0, 0.0), gyro_variance=1e-8, gyro_timeout_s=0.1)
    odometry.update(0.0, [0.0] * 6, [0.0] * 6)
    assert odometry.gyro(0.0, 0.5)
    fused = odometry.update(0.05, [0.0] * 6, [0.0] * 6)
    assert fused.gyro_used and fused.velocity.wz == pytest.approx(0.5, abs=1e-4)
    stale = odometry.update(0.2, [0.0] * 6, [0.0] * 6)
    assert not stale.gyro_used and stale.velocity.wz == 0.0
    assert not odometry.gyro(0.3, math.nan) and odometry.dropped["gyro_not_finite"] == 1


# ----------------------------------------------------------------- accuracy measures
def sample(time: float, x: float, y: float, yaw: float = 0.0) -> SimpleNamespace:
    return SimpleNamespace(time=time, x=x, y=y, yaw=yaw)


def test_trajectory_error_on_a_hand_computed_case():
    truth = [sample(t * 0.5, 0.1 * t, 0.0) for t in range(11)]  # 0.5 m in 5 s
    estimate = [sample(t * 0.5, 0.11 * t, 0.0) for t in range(11)]  # 10 % long
    error = trajectory_error(truth, estimate)
    assert error.path_length_m == pytest.approx(1.0)
    assert error.final_position_error_m == pytest.approx(0.1)
    assert error.final_error_share_of_path == pytest.approx(0.1)
    assert error.max_position_error_m == pytest.approx(0.1)
    assert error.rms_position_error_m == pytest.approx(math.sqrt(sum((0.01 * t) ** 2 for t in range(11)) / 11))


def test_yaw_changes_are_unwrapped_over_whole_turns():
    turning = [sample(t * 0.1, 0.0, 0.0, math.remainder(0.3 * t, 2 * math.pi)) for t in range(50)]
    assert unwrapped_yaw_change(turning) == pytest.approx(0.3 * 49)
    assert path_length([sample(0.0, 0, 0), sample(0.1, 0.01, 0), sample(0.2, 0.0, 0), sample(0.6, 0.3, 0.4)]) \
        == pytest.approx(0.5)  # the rocking between 0 and 0.5 s is not travel


# ----------------------------------------------------------------- the node's defaults
def test_the_contact_window_defaults_are_the_models_proven_limits():
    assert CONFIG["max_take_off_angle"] == pytest.approx(WINDOW.max_take_off, abs=1e-5)
    assert CONFIG["min_landing_angle"] == pytest.approx(WINDOW.min_landing, abs=1e-5)
    assert math.degrees(WINDOW.max_take_off) == pytest.approx(103.7287, abs=0.02)  # thesis eq. 8.16


def test_the_supported_weight_default_is_the_models_robot():
    from clhero_sim_control.robot_model import RobotModelParameters

    model = RobotModelParameters()
    mass = model.chassis_mass_kg + 6 * C160.mass_kg
    assert CONFIG["supported_weight"] == pytest.approx(mass * 9.81, rel=1e-3)
    assert CONFIG["leg_stiffness"] == model.leg_stiffness_n_per_m


def test_the_thesis_window_is_narrower_on_the_landing_side_and_both_are_windows():
    thesis = ContactWindow(math.radians(103.7287), math.radians(241.954))
    assert thesis.contains(math.radians(250.0)) and not WINDOW.contains(math.radians(250.0))
    assert WINDOW.contains(math.radians(300.0)) and not WINDOW.contains(math.radians(180.0))
    assert TRIPOD_2 == (2, 3, 6)


class RampingYawRate:
    """A velocity method whose yaw rate grows linearly with time: wz = rate_of_change * t."""

    name = "ramp"

    def __init__(self, rate_of_change: float) -> None:
        self.rate_of_change = rate_of_change

    def estimate(self, stamp_s, positions, velocities) -> BodyVelocity:
        return BodyVelocity(0.0, 0.0, self.rate_of_change * stamp_s, (1.0,) * 6, 0.0, True)

    def reset(self) -> None:
        pass


def test_the_yaw_is_integrated_with_the_trapezoid_rule():
    odometry = LegOdometry(RampingYawRate(0.4))
    integrate(odometry, 2.0, rate=20.0)  # 50 ms steps: a rectangle rule would be 20 mrad off
    assert odometry.pose.yaw == pytest.approx(0.5 * 0.4 * 2.0 ** 2, abs=1e-9)


def test_an_error_as_a_dict_carries_the_derived_figures():
    truth = [sample(0.0, 0.0, 0.0, 0.0), sample(1.0, 2.0, 0.0, 2.0)]
    estimate = [sample(0.0, 0.0, 0.0, 0.0), sample(1.0, 2.2, 0.0, 2.2)]
    figures = trajectory_error(truth, estimate).as_dict()
    assert figures["final_error_share_of_path"] == pytest.approx(0.1)
    assert figures["yaw_error_rad"] == pytest.approx(0.2) and figures["yaw_error_share"] == pytest.approx(0.1)
    assert figures["path_length_m"] == pytest.approx(2.0) and figures["final_position_error_m"] == pytest.approx(0.2)


# ----------------------------------------------------------------- least squares and eq. 8.19, by other means
def _reference_twist(rows, speeds, weights, sideways_row_weight=1.0):
    """Weighted least squares by its normal equations (not lstsq), and the weighted RMS."""
    import numpy as np

    w = np.repeat(np.asarray(weights, float), 2) * np.tile((1.0, sideways_row_weight), 6)
    targets = np.zeros(12)
    targets[0::2] = speeds
    twist = np.linalg.solve(rows.T @ (w[:, None] * rows), rows.T @ (w * targets))
    residuals = rows @ twist - targets
    return twist, math.sqrt(float(w @ residuals ** 2) / float(w.sum()))


def test_the_rigid_body_rows_are_the_hips_lever_arms():
    hips = {leg: (0.1 * leg, -0.05 * leg) for leg in range(1, 7)}
    rows = rigid_body_rows(hips)
    for leg in range(1, 7):
        x, y = hips[leg]
        assert list(rows[2 * (leg - 1)]) == [1.0, 0.0, -y] and list(rows[2 * leg - 1]) == [0.0, 1.0, x]


@pytest.mark.parametrize("sideways_row_weight", [1.0, 0.25, 3.0])
def test_a_slipping_leg_gives_the_least_squares_twist_and_its_weighted_rms(sideways_row_weight):
    rows = rigid_body_rows()
    speeds = [0.12, 0.31, 0.05, -0.07, 0.2, 0.16]  # no rigid body moves its legs so
    weights = [1.0, 0.5, 1.0, 0.0, 0.75, 1.0]
    twist, rms = solve_twist(rows, speeds, weights, sideways_row_weight)
    expected, expected_rms = _reference_twist(rows, speeds, weights, sideways_row_weight)
    assert list(twist) == pytest.approx(list(expected), abs=1e-12) and rms == pytest.approx(expected_rms, rel=1e-9)
    assert rms > 0.01
    if sideways_row_weight == 1.0:  # the default
        default_twist, default_rms = solve_twist(rows, speeds, weights)
        assert list(default_twist) == list(twist) and default_rms == rms


def test_the_rms_at_a_total_weight_of_one_and_of_none():
    rows = rigid_body_rows()
    speeds = [0.1, 0.3, 0.0, 0.0, 0.0, 0.0]
    twist, rms = solve_twist(rows, speeds, [0.25, 0.25, 0.0, 0.0, 0.0, 0.0])  # rows weigh 1 in all
    assert rms == pytest.approx(_reference_twist(rows, speeds, [0.25, 0.25, 0, 0, 0, 0])[1], rel=1e-9) and rms > 0.0
    twist, rms = solve_twist(rows, speeds, [0.0] * 6)  # nothing to fit: no disagreement either
    assert rms == 0.0


def test_the_thesis_method_reports_the_twist_and_the_legs_it_used():
    method = ThesisMethod(WINDOW, 0.080)
    assert ThesisMethod(WINDOW, 0.080).effective_radius_factor == 0.9125  # the original's calibration
    positions = [0.0, 0.3, 6.0, math.pi, math.pi, math.pi]  # legs 1-3 can touch
    velocities = [1.0, 2.0, 0.5, 0.0, 0.0, 0.0]  # unequal: the body turns as it goes
    velocity = method.estimate(0.0, positions, velocities)
    weights = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
    assert velocity.contact_weights == weights and velocity.supported
    speeds = [method.leg_speed(angle, rate) for angle, rate in zip(positions, velocities)]
    twist, rms = _reference_twist(rigid_body_rows(), speeds, weights)
    assert (velocity.vx, velocity.vy, velocity.wz) == pytest.approx(tuple(twist), abs=1e-12)
    assert abs(velocity.vx - velocity.vy) > 1e-3 and abs(velocity.wz - velocity.vy) > 1e-3
    assert velocity.residual_m_per_s == pytest.approx(rms, rel=1e-9)


def test_exactly_three_legs_that_can_touch_are_a_support():
    assert ThesisMethod(WINDOW, 0.080).contact_legs([0.0, 0.2, 6.1, math.pi, math.pi, math.pi]) == [0, 1, 2]


def test_the_thesis_keeps_the_three_nearest_vertical_of_any_candidates_wrapped_or_not():
    import random

    method = ThesisMethod(WINDOW, 0.080)
    generator = random.Random(8_19)
    for _ in range(300):
        positions = [generator.uniform(0.0, 2.0 * math.pi) + 2.0 * math.pi * generator.randint(-2, 2)
                     for _ in range(6)]
        candidates = [index for index, angle in enumerate(positions) if WINDOW.contains(angle)]
        expected = [] if len(candidates) < 3 else sorted(sorted(
            candidates, key=lambda index: abs(math.remainder(positions[index], 2.0 * math.pi)))[:3])
        assert method.contact_legs(positions) == expected, positions


def test_the_methods_defaults_are_the_shipped_configuration():
    arc, thesis = ArcMethod(WINDOW, C160), ThesisMethod(WINDOW, 0.080)
    assert (arc.leg_stiffness_n_per_m, arc.supported_weight_n, arc.touch_down_time_constant_s,
            arc.sideways_row_weight) == (CONFIG["leg_stiffness"], CONFIG["supported_weight"],
                                         CONFIG["touch_down_time_constant"], CONFIG["sideways_row_weight"])
    assert thesis.effective_radius_factor == CONFIG["thesis_effective_radius_factor"]


def _loads_by_bisection(depths, stiffness, weight):
    """The floor depth where the springs carry the weight, found by bisection (not the sorted sums)."""
    low, high = -1.0, 1.0
    for _ in range(200):
        floor = 0.5 * (low + high)
        carried = sum(stiffness * max(0.0, depth - floor) for depth in depths if depth is not None)
        low, high = (floor, high) if carried > weight else (low, floor)
    return [0.0 if depth is None else stiffness * max(0.0, depth - floor) for depth in depths]


def test_the_stance_loads_carry_the_weight_as_springs_from_the_deepest_leg_on():
    import random

    generator = random.Random(8166)
    cases = [[0.05, None, None, None, None, None], [0.08, 0.03, 0.0795, None, 0.02, None]]  # one leg; a deep pair
    cases += [[generator.choice([None, generator.uniform(0.0, 0.09)]) for _ in range(6)] for _ in range(200)]
    for depths in cases:
        if all(depth is None for depth in depths):
            assert stance_loads(depths, 8166.0, 60.26) == [0.0] * 6
            continue
        loads = stance_loads(depths, 8166.0, 60.26)
        assert loads == pytest.approx(_loads_by_bisection(depths, 8166.0, 60.26), abs=1e-6), depths
        assert sum(loads) == pytest.approx(60.26)


def test_a_landing_legs_share_rises_with_the_touch_down_lag_and_falls_at_once():
    method = ArcMethod(WINDOW, C160, touch_down_time_constant_s=0.05)
    first = method.load_shares(10.0, [0.05, None, None, 0.05, None, None])  # two legs carry half each
    assert first == pytest.approx([0.5, 0.0, 0.0, 0.5, 0.0, 0.0])
    step = method.load_shares(10.01, [0.05, 0.05, None, 0.05, None, None])  # leg 2 lands: a fifth of the way
    target = stance_loads([0.05, 0.05, None, 0.05, None, None], 8166.0, 60.26)
    assert step[1] == pytest.approx(0.2 * target[1] / 60.26)
    assert step[0] == pytest.approx(target[0] / 60.26)  # leg 1's share fell: at once, not lagged
    late = method.load_shares(10.09, [0.05, 0.05, None, 0.05, None, None])  # 80 ms later: past the lag, no overshoot
    assert late == pytest.approx([share / 60.26 for share in target])


def _depth_angle(depth):
    """A c160 leg angle in its contact window reaching `depth` below the hip (by bisection)."""
    low, high = 0.0, WINDOW.max_take_off
    for _ in range(100):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if lowest_point_depth(C160, middle) > depth else (low, middle)
    return low


@pytest.mark.parametrize("loaded, at_rest", [(1, True), (2, False)])
def test_the_arc_method_needs_two_legs_carrying_load(loaded, at_rest):
    deepest = lowest_point_depth(C160, 0.0)
    shallow = _depth_angle(deepest - 0.05)  # 5 cm shallower: far above the floor the deep legs set
    positions = [0.0] * loaded + [shallow] * (3 - loaded) + [math.pi] * 3
    velocity = ArcMethod(WINDOW, C160).estimate(0.0, positions, [1.0] * 6)
    assert sum(1 for share in velocity.contact_weights if share > 0.0) == (0 if at_rest else loaded)
    assert velocity.supported is not at_rest


def test_the_arc_method_reports_the_weighted_twist_of_its_loaded_legs():
    from clhero_odom.leg_odometry import hip_speed

    method = ArcMethod(WINDOW, C160)
    positions = [0.0, 0.2, 6.1, 0.1, math.pi, 5.9]
    velocities = [1.0, 2.5, 0.4, 1.5, 0.0, 0.8]  # unequal: the body turns and skids as it goes
    velocity = method.estimate(0.0, positions, velocities)
    shares = velocity.contact_weights
    depths = method.depths(positions)
    speeds = [hip_speed(rate, depth, share * method.supported_weight_n / method.leg_stiffness_n_per_m)
              if share > 0.0 else 0.0 for rate, depth, share in zip(velocities, depths, shares)]
    twist, rms = _reference_twist(rigid_body_rows(), speeds, shares, method.sideways_row_weight)
    assert (velocity.vx, velocity.vy, velocity.wz) == pytest.approx(tuple(twist), abs=1e-12)
    assert abs(velocity.vy - velocity.wz) > 1e-3 and abs(velocity.vx - velocity.vy) > 1e-3
    assert velocity.residual_m_per_s == pytest.approx(rms, rel=1e-9)



def published_stamps(first_state_ns: int, last_state_ns: int, reset_after_ns: int = -1) -> list[int]:
    """The stamps the estimator publishes for leg states every 5 ms (standing legs) [ns]."""
    from clhero_odom.estimator import OdometryEstimator, OdometryParameters
    from clhero_odom.dead_reckoning import Pose2D
    estimator = OdometryEstimator(OdometryParameters())
    stamps = []
    for stamp in range(first_state_ns, last_state_ns + 1, 5_000_000):
        seconds = stamp // 1_000_000_000 + (stamp % 1_000_000_000) * 1e-9  # as messages.stamp_seconds reads it
        if estimator.leg_state(seconds, [0.0] * 6, [0.0] * 6):
            stamps.append(stamp)
        if stamp == reset_after_ns:
            estimator.reset(Pose2D(0.0, 0.0, 0.0))
    return stamps


def test_the_estimates_are_published_on_a_grid_of_sim_time_whatever_the_first_state():
    """50 Hz from sim time 0: a run whose first leg state came 5 ms late publishes at the same
    stamps from the first whole period on, and a state on the dot is in its period (1.16 s x 50
    in floats is 57.99999999999999)."""
    on_time, late = published_stamps(0, 200_000_000), published_stamps(5_000_000, 200_000_000)
    assert on_time == list(range(0, 200_000_001, 20_000_000))
    assert late == [5_000_000, *on_time[1:]]
    assert published_stamps(1_140_000_000, 1_200_000_000) == [1_140_000_000 + k * 20_000_000 for k in range(4)]
    reset = published_stamps(0, 60_000_000, reset_after_ns=25_000_000)  # the state after a reset goes out
    assert reset == [0, 20_000_000, 30_000_000, 40_000_000, 60_000_000]
