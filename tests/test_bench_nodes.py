"""The test bench's nodes over DDS (in-process): bench_control's set-points from capture frames,
its stop on a silent trackable with the reason on /diagnostics, the reset service both ways, a
malformed pose refused without harm, and its parameters taking effect at run time."""

from __future__ import annotations

import math
import time

import pytest
from chain_helpers import Spinner, wait_until

from clhero_core.ros.topics import BELT_SET_POINT, DIAGNOSTICS, mocap_pose_topic


def _pose_message(stamp: float, x: float, w: float = 1.0):
    from geometry_msgs.msg import PoseStamped

    from clhero_core.ros.messages import time_message

    message = PoseStamped()
    message.header.stamp = time_message(stamp)
    message.pose.position.x = x
    message.pose.orientation.w = w
    return message


@pytest.fixture
def bench(ros_context):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rclpy.parameter import Parameter

    from clhero_msgs.msg import BeltSpeed
    from clhero_test_bench.bench_control import BenchControlNode

    control = BenchControlNode(context=ros_context, parameter_overrides=[Parameter("pose_timeout_s", value=0.3)])
    peer = rclpy.create_node("bench_peer", context=ros_context)
    heard = {"set_points": [], "diagnostics": []}
    peer.create_subscription(BeltSpeed, BELT_SET_POINT, lambda m: heard["set_points"].append(m), 100)
    peer.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: heard["diagnostics"].extend(
        s for s in m.status if s.name == "bench_control"), 100)
    robot = peer.create_publisher(PoseStamped, mocap_pose_topic("clhero"), 100)
    bench_pose = peer.create_publisher(PoseStamped, mocap_pose_topic("test_bench"), 100)
    spinner = Spinner([control, peer])
    assert wait_until(lambda: robot.get_subscription_count() and bench_pose.get_subscription_count(), 5.0)

    def frame(x: float) -> None:
        now = control.get_clock().now().nanoseconds * 1e-9
        bench_pose.publish(_pose_message(now, 0.0))
        robot.publish(_pose_message(now, x))

    yield control, peer, frame, robot, heard
    spinner.stop()
    control.destroy_node()
    peer.destroy_node()


@pytest.mark.slow
def test_frames_give_set_points_a_silent_trackable_stops_the_belt_and_a_reset_restarts_it(bench):
    from std_srvs.srv import Trigger

    from clhero_core.ros.services import call_blocking

    control, peer, frame, robot, heard = bench
    for _ in range(40):
        frame(0.2)  # ahead of the centre: the belt speeds up
        time.sleep(0.01)
    assert wait_until(lambda: len(heard["set_points"]) >= 40, 3.0)
    speeds = [message.speed for message in heard["set_points"]]
    assert speeds[-1] > speeds[0] >= 0.0 and speeds[-1] <= 2.0
    silent_from = time.monotonic()
    assert wait_until(lambda: any(s.level == s.ERROR and "pose is silent" in s.message for s in heard["diagnostics"]), 3.0)
    assert time.monotonic() - silent_from >= 0.3 - 0.05
    assert wait_until(lambda: heard["set_points"][-1].speed == 0.0, 3.0)  # ramped to a stop
    client = peer.create_client(Trigger, "/bench_control/reset")
    answer = call_blocking(client, Trigger.Request(), 5.0)
    assert answer is not None and not answer.success and "cannot be cleared" in answer.message  # still silent
    frame(0.0)
    answer = call_blocking(client, Trigger.Request(), 5.0)
    assert answer.success, answer.message
    for _ in range(10):
        frame(0.0)
        time.sleep(0.01)
    assert control.last_order.state.value == "running"


@pytest.mark.slow
def test_a_malformed_pose_is_refused_and_the_node_goes_on(bench):
    control, peer, frame, robot, heard = bench
    robot.publish(_pose_message(1.0, math.nan))
    robot.publish(_pose_message(1.0, 0.0, w=0.5))  # not a unit quaternion
    time.sleep(0.2)
    frame(0.1)
    assert wait_until(lambda: heard["set_points"], 3.0)
    assert control.context.ok()


@pytest.mark.slow
@pytest.mark.parametrize("name, value, where", [
    ("proportional_gain", 2.5, lambda s: s.gains.proportional), ("integral_gain", 0.7, lambda s: s.gains.integral),
    ("derivative_gain", 0.1, lambda s: s.gains.derivative), ("max_belt_speed", 1.2, lambda s: s.limits.highest),
    ("max_belt_acceleration", 1.5, lambda s: s.acceleration), ("pose_timeout_s", 0.4, lambda s: s.pose_timeout_s),
    ("safe_half_length_m", 0.5, lambda s: s.safe_zone.half_length),
    ("safe_half_width_m", 0.25, lambda s: s.safe_zone.half_width),
    ("capture_half_length_m", 4.0, lambda s: s.capture_volume.half_length),
    ("capture_half_width_m", 3.0, lambda s: s.capture_volume.half_width),
    ("target_x_m", 0.1, lambda s: s.target_x)])
def test_the_bench_control_parameters_take_effect_at_once(ros_context, name, value, where):
    from rclpy.parameter import Parameter

    from clhero_test_bench.bench_control import BenchControlNode

    control = BenchControlNode(context=ros_context)
    try:
        assert control.set_parameters([Parameter(name, value=value)])[0].successful
        assert where(control.control.settings) == value
        assert control.control.pid.gains == control.control.settings.gains  # applied to the PID too
        assert control.control.ramp.acceleration == control.control.settings.acceleration
        refused = control.set_parameters([Parameter("max_belt_speed", value=2.001)])[0]  # beyond eq. 11.13's bench
        assert not refused.successful and where(control.control.settings) == value
        read_only = control.set_parameters([Parameter("robot_tracker", value="other")])[0]
        assert not read_only.successful
    finally:
        control.destroy_node()


@pytest.mark.slow
@pytest.mark.parametrize("log_expected", [True, False], ids=["bench_log_expected", "bench_log_not_expected"])
def test_the_physics_waits_at_its_start_for_bench_control_and_an_expected_bench_log(ros_context, log_expected):
    """In lockstep with --bench the first step waits until bench_control listens to the captures
    and answers on belt/set_point and, when expected, bench_log listens to the captures and
    belt/state: its log then starts at the first capture on every run. Not expected, bench_log's
    absence holds nothing up."""
    import threading

    import rclpy
    from geometry_msgs.msg import PoseStamped

    from clhero_msgs.msg import BeltSpeed
    from clhero_sim_control.sim_bench import BENCH_CONTROL_NODE, BENCH_LOG_NODE, SimulatedBench
    from clhero_sim_control.sim_parameters import BenchSimSettings
    from clhero_sim_control.mocap import MocapSettings
    from clhero_sim_control.simulation import RobotSimulation
    from clhero_sim_control.terrain import TreadmillWorld
    from clhero_sim_control.treadmill import TreadmillSettings
    from clhero_core.ros.topics import BELT_STATE

    settings = BenchSimSettings(mocap=True, mocap_settings=MocapSettings(), robot_tracker="clhero",
                                bench_tracker="test_bench", capture_frame="world",
                                treadmill=TreadmillSettings(0.5, 0.02, lockstep=True, expected=True),
                                belt_state_rate_hz=50.0, log_expected=log_expected)
    simulation_node = rclpy.create_node("sim_control_interface", context=ros_context)
    bench = SimulatedBench(simulation_node, RobotSimulation(world=TreadmillWorld()), settings, lockstep=True)
    control = rclpy.create_node(BENCH_CONTROL_NODE, context=ros_context)
    for tracker in ("clhero", "test_bench"):
        control.create_subscription(PoseStamped, mocap_pose_topic(tracker), lambda message: None, 10)
    control.create_publisher(BeltSpeed, BELT_SET_POINT, 10)
    started = threading.Event()
    stepping = threading.Thread(target=lambda: (bench.before_step(0.005, 5.0, lambda: True, True, lambda: None),
                                                started.set()), daemon=True)
    stepping.start()
    log = None
    try:
        if log_expected:
            assert not started.wait(2.0), "the physics stepped before bench_log listened"
            log = rclpy.create_node(BENCH_LOG_NODE, context=ros_context)
            for tracker in ("clhero", "test_bench"):
                log.create_subscription(PoseStamped, mocap_pose_topic(tracker), lambda message: None, 10)
            assert not started.wait(1.0), "the physics stepped before bench_log listened to belt/state"
            log.create_subscription(BeltSpeed, BELT_STATE, lambda message: None, 10)
        assert started.wait(10.0), "the physics did not step once the bench's nodes were on the graph"
        assert bench.treadmill.answered  # bench_control still awaited
    finally:
        stepping.join(timeout=70.0)
        for node in (control, log, simulation_node):
            if node is not None:
                node.destroy_node()
