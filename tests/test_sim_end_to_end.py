"""The full ROS 2 chain on MuJoCo in separate processes: the walking patterns, orders, emergency
stop and the simulation's services, on the `sim` profile (sim time, faster than real time) and on
the `hil` profile (the hardware interface over CAN to emulated MCD EPOS drives, wall time)."""

from __future__ import annotations

import math
import time

import pytest
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from robot_checks import assert_halted, borrowed, free_port, fresh_start, hil_overrides, simulated_stack

from clhero_core.leg_geometry import geometric_half_step
from clhero_core.robot_geometry import HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, LASER_MOUNT_POSITION_M, LEG_SHAPES
from clhero_core.ros.messages import stamp_ns
from clhero_core.ros.qos import LATCHED_QOS, MEASUREMENT_QOS
from clhero_gait_controller.patterns.tripod import TripodState
from clhero_gait_controller.response_codes import ControlAnswer
from clhero_harness.sim_session import SimulatedRobot, unwrap_yaw_change
from clhero_sim_control.laser import LaserSettings
from clhero_sim_control.robot_description import robot_description
from clhero_sim_control.sim_control_interface import SCAN_TOPIC

pytestmark = pytest.mark.slow

URG_STEP_RAD = 2.0 * math.pi / 1024

#: The sim profile runs in lockstep, as fast as it computes (its figures do not depend on the
#: speed). The hil profile (hardware interface over CAN to emulated drives on MuJoCo) runs on wall
#: time: 1x.
REAL_TIME_FACTORS = {"sim": 0.0, "hil": 1.0}
TIMEOUT_S = 60.0
#: Whole cycles of the walk on each profile (hil runs on wall time: fewer, each as long as on the robot).
WALK_CYCLES = {"sim": 10, "hil": 4}
#: How near the prediction of eq. 9.13 a shortened step's ratio to the long one comes on each
#: profile (relative). A short step comes out relatively longer than the geometric prediction once
#: a phase switches a decision tick or more after its legs arrive (they switch 5 deg early and
#: carry on): in lockstep the sim profile's ratio is 0.747 on every run (10 ms ticks, 5 ms
#: command delay; 0.73 with no delay), hil's (CANopen, emulated drives, wall time) measured
#: 0.70-0.745, against the predicted 0.677.
STEP_RATIO_TOLERANCE = {"sim": 0.12, "hil": 0.15}
#: How near eq. 9.13 the walked half-step comes (relative), and the largest drift across the start
#: heading (a share of the distance). The sim profile runs in lockstep: the same walk every run
#: (99.5 % of eq. 9.13, drift 0.4 % here), so its bounds are the physics' margin, no longer the machine's
#: (they were 5 % and 3 % for both); hil runs on wall time through CANopen.
HALF_STEP_TOLERANCE = {"sim": 0.02, "hil": 0.05}
DRIFT_SHARE = {"sim": 0.01, "hil": 0.03}
#: The distance per half-step each profile walked [m]: the hil walk is compared with the sim one.
WALKED_HALF_STEPS: dict[str, float] = {}
C160 = LEG_SHAPES["c160"]


#: After the robot is put down lying, how long it takes to come to rest [s of sim time].
LYING_SETTLE_S = 1.0
#: What the laser reads of the legs raised beside the chassis: 0.21-0.28 m (docs/mapping.md),
#: widened by the URG's 30 mm accuracy near the sensor (its noise is clipped there) [m].
LEG_READINGS_M = (0.21 - LaserSettings.near_accuracy_m, 0.28 + LaserSettings.near_accuracy_m)


@pytest.fixture(scope="module", params=sorted(REAL_TIME_FACTORS, reverse=True))
def robot(request, tmp_path_factory, shared_sim_stack):
    """The whole stack on the sim profile, then on the hil profile: every test runs on both."""
    profile = request.param
    logs = tmp_path_factory.mktemp(f"{profile}_logs")
    overrides = hil_overrides(free_port(), [f"hw_control_interface.offsets_file={logs / 'offsets.json'}"]) \
        if profile == "hil" else []
    if profile == "sim":
        with borrowed(shared_sim_stack, REAL_TIME_FACTORS[profile]) as simulated:
            yield simulated
        return
    with simulated_stack(logs, REAL_TIME_FACTORS[profile], profile=profile, overrides=overrides) as simulated:
        yield simulated


def stand(robot: SimulatedRobot) -> None:
    assert robot.orders.start("stand_up").ok
    assert robot.wait_until(lambda: robot.legs_near(0.0, math.radians(3.0)) and robot.legs_still(0.05), TIMEOUT_S)


def cycles(robot: SimulatedRobot, pattern: str, count: int, since: float) -> list:
    """Sim times of count + 1 successive entries into the first phase (count whole cycles)."""
    entries = robot.wait_for_state_entries(pattern, TripodState.FIRST_PHASE, count + 1, since=since, timeout=TIMEOUT_S)
    assert len(entries) >= count + 1, f"{pattern}: only {len(entries)} entries into its first phase"
    return entries[:count + 1]


def advance(robot: SimulatedRobot, start_time: float, end_time: float) -> tuple[float, float]:
    """(distance along the start heading, drift across it) between two sim times."""
    return robot.pose_at(start_time).moved_to(robot.pose_at(end_time))


def test_stand_up_ends_with_every_leg_within_3_deg_of_0(robot):
    fresh_start(robot)
    stand(robot)
    assert robot.latest_pose().z > 0.15  # standing tallest: about twice the leg radius


def test_the_tripod_gait_walks_as_predicted_and_straight_and_as_far_on_hil_as_on_sim(robot):
    profile = robot.bringup.profile.name
    since = fresh_start(robot)
    assert robot.orders.start("alternating_tripod", "ground_angle: 1.047, ground_velocity: 1.0").ok
    entries = cycles(robot, "alternating_tripod", WALK_CYCLES[profile], since)
    distance, drift = advance(robot, entries[0].time, entries[-1].time)
    half_step = WALKED_HALF_STEPS[profile] = distance / (2 * WALK_CYCLES[profile])
    predicted = geometric_half_step(C160, 1.047)
    assert half_step == pytest.approx(predicted, rel=HALF_STEP_TOLERANCE[profile])
    assert abs(drift) < DRIFT_SHARE[profile] * distance
    if profile == "hil":  # the same gait through CANopen and emulated drives: as far as on sim
        assert "sim" in WALKED_HALF_STEPS, "the sim profile walks first (the fixture's order)"
        assert half_step == pytest.approx(WALKED_HALF_STEPS["sim"], rel=0.05)
        status = robot.observer.status
        assert status is not None and status.commands_applied == 0  # its legs_command input is unused on hil


def test_update_args_ground_angle_shortens_the_step_at_the_next_phase(robot):
    since = fresh_start(robot)
    assert robot.orders.start("alternating_tripod", "ground_angle: 1.047").ok
    before = cycles(robot, "alternating_tripod", 3, since)
    long_step = advance(robot, before[0].time, before[-1].time)[0] / 6
    assert robot.orders.update_args("alternating_tripod", "ground_angle: 0.7").ok
    changed_at = robot.sim_time()
    after = cycles(robot, "alternating_tripod", 4, changed_at)[1:]  # skip the cycle in which it changed
    short_step = advance(robot, after[0].time, after[-1].time)[0] / 6
    expected_ratio = geometric_half_step(C160, 0.7) / geometric_half_step(C160, 1.047)
    assert short_step < long_step
    assert short_step / long_step == pytest.approx(expected_ratio, rel=STEP_RATIO_TOLERANCE[robot.bringup.profile.name])


def test_pause_freezes_the_robot_and_continue_resumes(robot):
    since = fresh_start(robot)
    assert robot.orders.start("alternating_tripod").ok
    cycles(robot, "alternating_tripod", 1, since)
    assert robot.orders.pause("alternating_tripod").ok
    robot.wait_sim_time(0.3)  # the halt takes effect
    frozen = robot.latest_pose()
    state = robot.orders.status().active_state
    robot.wait_sim_time(1.5)
    moved = math.hypot(robot.latest_pose().x - frozen.x, robot.latest_pose().y - frozen.y)
    assert moved < 0.002
    assert robot.legs_still(0.05) and robot.orders.status().active_state == state
    assert robot.orders.resume("alternating_tripod").ok
    robot.wait_sim_time(2.0)
    assert robot.latest_pose().x - frozen.x > 0.1


def test_stop_halts_all_legs(robot):
    since = fresh_start(robot)
    assert robot.orders.start("alternating_tripod").ok
    cycles(robot, "alternating_tripod", 1, since)
    stopped_at = robot.sim_time()
    assert robot.orders.stop("alternating_tripod").ok
    assert_halted(robot, stopped_at, within=0.3)
    assert robot.orders.status().active_pattern == ""


def test_the_emergency_stop_halts_a_walking_robot_within_0_2_s_of_sim_time(robot):
    since = fresh_start(robot)
    assert robot.orders.start("alternating_tripod").ok
    cycles(robot, "alternating_tripod", 1, since)
    requested_at = robot.sim_time()
    ok, message = robot.orders.set_emergency_stop(True)
    assert ok, message
    try:
        assert_halted(robot, requested_at, within=0.2)
        halts = [c for c in list(robot.observer.commands) if c.time >= requested_at - 0.05 and c.source_pattern == ""
                 and not any(c.position_command) and not any(c.velocities)]
        assert halts, "the command interface sent no halt"
        assert halts[0].time - requested_at < 0.1
    finally:
        robot.orders.set_emergency_stop(False)


@pytest.mark.parametrize("direction, sign", [("left", +1.0), ("right", -1.0)])
def test_turn_changes_yaw_in_the_commanded_sense(robot, direction, sign):
    since = fresh_start(robot)
    assert robot.orders.start("turn", f"direction: {direction}").ok
    entries = cycles(robot, "turn", 2, since)
    poses = [pose for pose in list(robot.observer.poses) if entries[0].time <= pose.time <= entries[-1].time]
    yaw = unwrap_yaw_change(poses)
    assert sign * yaw > math.radians(30.0)  # the walk report turns 90 deg in about two cycles
    start, end = poses[0], poses[-1]
    assert math.hypot(end.x - start.x, end.y - start.y) < 0.15  # in place


def test_lay_down_ends_with_the_chassis_on_the_floor(robot):
    fresh_start(robot)
    stand(robot)
    assert robot.orders.start("lay_down").ok
    assert robot.wait_until(lambda: robot.legs_near(math.pi, math.radians(3.0)) and robot.legs_still(0.05),
                            TIMEOUT_S)
    robot.wait_sim_time(0.3)
    assert robot.latest_pose().z == pytest.approx(HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, abs=0.003)


def test_an_aerial_speed_beyond_the_motor_is_refused_and_changes_nothing(robot):
    fresh_start(robot)

    def listed():
        return next(info for info in robot.orders.status().patterns if info.pattern_name == "alternating_tripod")

    before = listed().current_args
    answer = robot.orders.start("alternating_tripod", "ground_angle: 0.2, ground_velocity: 2.0")
    assert answer.code == ControlAnswer.CONSTRAINT_VIOLATED and "air_velocity" in answer.message
    assert robot.orders.status().active_pattern == ""
    assert [c.name for c in listed().constraints] == ["air_velocity", "wide_side_sweep"]
    assert listed().current_args == before


def test_the_laser_scans_in_its_frame_every_tenth_of_a_second_of_sim_time(robot):
    """The URG-04LX (clhero_sim_control/laser.py) on `scan`: 683 beams over 239.8 deg in the
    `laser` frame, 10 scans per second of sim time; on the flat floor only the legs, raised beside
    the chassis, are within its range."""
    fresh_start(robot)
    robot.wait_sim_time(LYING_SETTLE_S)  # put down at the origin: come to rest before looking
    scans = []
    node = robot.observer.node
    subscription = node.create_subscription(LaserScan, SCAN_TOPIC, scans.append, MEASUREMENT_QOS)
    try:
        assert robot.wait_until(lambda: len(scans) >= 5, TIMEOUT_S)
    finally:
        node.destroy_subscription(subscription)
    stamps = [stamp_ns(scan.header.stamp) for scan in scans]
    assert all(stamp % 100_000_000 == 0 for stamp in stamps)
    assert {later - earlier for earlier, later in zip(stamps, stamps[1:5])} == {100_000_000}
    for scan in scans:
        assert scan.header.frame_id == "laser" and len(scan.ranges) == 683
        assert (scan.angle_min, scan.angle_max) == pytest.approx((-340 * URG_STEP_RAD, 342 * URG_STEP_RAD))
        assert (scan.range_min, scan.range_max, scan.scan_time) == pytest.approx((0.02, 5.6, 0.1))
        unexpected = [(index, round(value, 3)) for index, value in enumerate(scan.ranges)
                      if not (math.isinf(value) and value > 0 or LEG_READINGS_M[0] <= value <= LEG_READINGS_M[1])]
        assert not unexpected, (f"scan at {stamp_ns(scan.header.stamp) * 1e-9:.3f} s: readings other than the "
                                f"legs' (beam, m): {unexpected[:12]}; robot {robot.latest_pose()}")


def test_the_robots_description_and_frames_are_on_the_graph(robot):
    """/robot_description (the generated URDF), /tf_static (the fixed frames: the laser where
    Fig. 10.1 puts it) and /tf (the legs' joints at their angles, the odometry's odom ->
    base_link): what RViz, a SLAM and Nav2 read (docs/mapping.md)."""
    fresh_start(robot)
    node = robot.observer.node
    descriptions, static, moving = [], {}, {}

    def on_tf(store: dict, message: TFMessage) -> None:
        for transform in message.transforms:
            store[(transform.header.frame_id, transform.child_frame_id)] = transform

    subscriptions = [node.create_subscription(String, "/robot_description", descriptions.append, LATCHED_QOS),
                     node.create_subscription(TFMessage, "/tf_static", lambda m: on_tf(static, m), LATCHED_QOS),
                     node.create_subscription(TFMessage, "/tf", lambda m: on_tf(moving, m), 100)]
    wanted = [("odom", "base_link")] + [("base_link", f"leg_{leg}_hub") for leg in range(1, 7)] + \
        [(f"leg_{leg}_hub", f"leg_{leg}") for leg in range(1, 7)]
    try:
        assert robot.wait_until(lambda: descriptions and ("base_link", "laser") in static
                                and all(pair in moving for pair in wanted), TIMEOUT_S), sorted(moving)
    finally:
        for subscription in subscriptions:
            node.destroy_subscription(subscription)
    assert descriptions[-1].data == robot_description()
    laser = static[("base_link", "laser")].transform.translation
    assert (laser.x, laser.y, laser.z) == pytest.approx(LASER_MOUNT_POSITION_M)
    assert static[("base_link", "base_footprint")].transform.translation.z == pytest.approx(-2 * C160.outer_radius_m)
    legs = robot.latest_legs().positions  # lying still after fresh_start
    for leg in range(1, 7):
        rotation = moving[("base_link", f"leg_{leg}_hub")].transform.rotation
        assert abs(rotation.x) < 1e-9 and abs(rotation.z) < 1e-9  # about +y
        angle = 2.0 * math.atan2(rotation.y, rotation.w)
        assert math.remainder(angle - legs[leg - 1], 2.0 * math.pi) == pytest.approx(0.0, abs=0.02)


def test_simulation_services_pause_step_set_pose_reset(robot):
    fresh_start(robot)
    observer = robot.observer
    assert observer.pause(True).success
    try:
        # The status is awaited on wall time, the held tick not let go: in lockstep the simulation
        # is then paused while it waits for that tick's answer, and must not take one step more
        # once it comes (the wait below lets the tick go).
        deadline = time.monotonic() + 5.0
        while not (observer.status is not None and observer.status.paused) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert observer.status.paused
        frozen = observer.status.sim_time
        robot.wait_until(lambda: False, 0.5)
        assert observer.status.sim_time == pytest.approx(frozen)
        stepped = observer.step(250)
        assert stepped.ans == 0 and stepped.sim_time == pytest.approx(frozen + 0.25, abs=1e-6)
        assert observer.set_pose(0.5, 0.0, 0.0, [0.0] * 6, z=math.nan).ans == 0
        assert observer.set_pose(0.5, 0.0, 0.0, [0.0] * 5).ans == 1  # five legs: refused
    finally:
        assert observer.pause(False).success
    assert observer.step(10).ans == 1  # running: stepping is refused
    robot.wait_sim_time(0.5)
    assert robot.latest_pose().x == pytest.approx(0.5, abs=0.02) and robot.latest_pose().z > 0.15
    assert observer.reset().success
    robot.wait_sim_time(0.5)
    assert abs(robot.latest_pose().x) < 0.02 and robot.latest_pose().z < 0.07
