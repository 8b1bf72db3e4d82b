"""Every parameter of every node of each bring-up profile either takes effect when set at run time,
with a behaviour test of its change named here, or is read-only (a set is refused with a reason),
and every node refuses use_sim_time at run time (clhero_core.ros.parameters). The profiles run for
real (their processes, their parameter files); the nodes are asked over their parameter services,
as `ros2 param list` / `describe` ask them."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import rclpy
from rclpy.parameter import Parameter
from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters

from clhero_bringup.profiles import Bringup, load_profile
from clhero_core.ros.parameters import USE_SIM_TIME_REFUSAL
from clhero_core.ros.services import call_blocking
from clhero_core.ros.spinning import SpinThread

HERE = Path(__file__).parent
RUN_TIME = "test_parameters_at_run_time.py"

#: (node, parameter) -> the test of its change at run time ("file::test").
LIVE_PARAMETER_TESTS = {
    ("command_interface", "max_leg_velocity"):
        f"{RUN_TIME}::test_a_lowered_velocity_limit_halts_the_faster_legs_and_refuses_faster_commands",
    ("command_interface", "max_leg_acceleration"): f"{RUN_TIME}::test_the_gate_applies_new_limits_and_timeouts_at_once",
    ("command_interface", "pattern_timeout_s"): f"{RUN_TIME}::test_the_gate_applies_new_limits_and_timeouts_at_once",
    ("gait_pattern_interface", "operator_timeout_s"):
        f"{RUN_TIME}::test_the_gait_pattern_interface_timeouts_take_effect",
    ("gait_pattern_interface", "pattern_liveness_timeout_s"):
        f"{RUN_TIME}::test_the_gait_pattern_interface_timeouts_take_effect",
    ("sim_control_interface", "real_time_factor"):
        f"{RUN_TIME}::test_the_real_time_factor_set_at_run_time_paces_the_simulation",
    **{("bench_control", name): "test_bench_nodes.py::test_the_bench_control_parameters_take_effect_at_once"
       for name in ("proportional_gain", "integral_gain", "derivative_gain", "max_belt_speed",
                    "max_belt_acceleration", "pose_timeout_s", "safe_half_length_m", "safe_half_width_m",
                    "capture_half_length_m", "capture_half_width_m", "target_x_m")},
    **{("belt_drive", name): "test_bench_belt_drive.py::test_its_parameters_take_effect_or_are_refused"
       for name in ("max_acceleration", "set_point_timeout_s")},
}

#: Nodes each profile must show (all of its nodes are checked; these guard against checking none).
EXPECTED_NODES = {
    "sim": {"sim_control_interface", "command_interface", "gait_pattern_interface", "alternating_tripod",
            "legs_odometry", "robot_frames", "clhero_vel_interface"},
    "teleop": {"clhero_teleop_joy"},
    "sim --bench": {"sim_control_interface", "command_interface", "gait_pattern_interface", "legs_odometry",
                    "bench_control", "bench_log", "robot_frames"},
    "hil": {"can_hub", "sim_control_interface", "hw_control_interface", "command_interface",
            "gait_pattern_interface", "offset_setting", "legs_odometry", "robot_frames", "clhero_vel_interface"},
}
#: Entries that may end at start here: joy_publisher needs evdev and a pad (its parameters are
#: declared through the same read-only default).
MAY_END = {"teleop": {"joy_publisher"}}
#: How long the graph must stay the same before the nodes are asked [s].
GRAPH_SETTLED_S = 2.0
START_TIMEOUT_S = 60.0
CALL_TIMEOUT_S = 5.0
CALL_ATTEMPTS = 3


def test_every_named_run_time_test_exists():
    for node_parameter, test in LIVE_PARAMETER_TESTS.items():
        file_name, test_name = test.split("::")
        assert f"def {test_name}(" in (HERE / file_name).read_text(), (node_parameter, test)


def settled_node_names(probe: rclpy.node.Node, expected: set[str]) -> set[str]:
    """The nodes of the graph once the expected ones are there and it has stopped changing."""
    deadline = time.monotonic() + START_TIMEOUT_S
    names: set[str] = set()
    stable_since = time.monotonic()
    while time.monotonic() < deadline:
        now = {name for name, namespace in probe.get_node_names_and_namespaces()
               if namespace == "/" and name != probe.get_name()}
        if now != names:
            names, stable_since = now, time.monotonic()
        elif expected <= names and time.monotonic() - stable_since > GRAPH_SETTLED_S:
            return names
        time.sleep(0.1)
    pytest.fail(f"nodes missing after {START_TIMEOUT_S:g} s: {sorted(expected - names)} (seen: {sorted(names)})")


def call(probe: rclpy.node.Node, service_type, name: str, request):
    """One parameter service call, asked again when no answer comes within CALL_TIMEOUT_S: a ROS 2
    service is two topics, and a new client's request or its answer can be lost while their
    endpoints are still being matched (seen twice in full runs, once for each of two nodes, never
    when asked again); every call here may be repeated without changing anything."""
    client = probe.create_client(service_type, name)
    try:
        assert client.wait_for_service(timeout_sec=CALL_TIMEOUT_S), f"no {name}"
        for _ in range(CALL_ATTEMPTS):
            response = call_blocking(client, request, CALL_TIMEOUT_S)
            if response is not None:
                return response
        pytest.fail(f"{name} did not answer {CALL_ATTEMPTS} calls of {CALL_TIMEOUT_S:g} s")
    finally:
        probe.destroy_client(client)


@pytest.mark.slow
@pytest.mark.parametrize("profile_name", sorted(EXPECTED_NODES))
def test_every_parameter_takes_effect_or_is_read_only(profile_name, ros_context, tmp_path):
    name, _, option = profile_name.partition(" ")
    profile = load_profile(name).with_bench(tmp_path) if option == "--bench" else load_profile(name)
    bringup = Bringup(profile, tmp_path / "logs")
    probe = rclpy.create_node("parameter_policy_probe", context=ros_context)
    spinner = SpinThread([probe])
    bringup.start()
    try:
        names = settled_node_names(probe, EXPECTED_NODES[profile_name])
        services = {name for name, _ in probe.get_service_names_and_types()}
        neither, live_seen = [], set()
        for node_name in sorted(names):
            if f"/{node_name}/list_parameters" not in services:
                continue  # a node without parameter services (a service caller's own) has none to set
            listed = call(probe, ListParameters, f"/{node_name}/list_parameters", ListParameters.Request())
            parameter_names = list(listed.result.names)
            described = call(probe, DescribeParameters, f"/{node_name}/describe_parameters",
                             DescribeParameters.Request(names=parameter_names))
            for descriptor in described.descriptors:
                if descriptor.name == "use_sim_time" or descriptor.read_only:
                    continue
                if (node_name, descriptor.name) in LIVE_PARAMETER_TESTS:
                    live_seen.add((node_name, descriptor.name))
                else:
                    neither.append(f"{node_name}.{descriptor.name}")
            refused = call(probe, SetParameters, f"/{node_name}/set_parameters", SetParameters.Request(
                parameters=[Parameter("use_sim_time", value=True).to_parameter_msg()])).results[0]
            assert not refused.successful and refused.reason == USE_SIM_TIME_REFUSAL, (node_name, refused)
        assert not neither, f"neither read-only nor with a run-time test in LIVE_PARAMETER_TESTS: {neither}"
        asked = {node for node, _ in live_seen} | {node for node in names if f"/{node}/list_parameters" in services}
        assert EXPECTED_NODES[profile_name] <= asked, sorted(EXPECTED_NODES[profile_name] - asked)
        dead = [spec.name for spec, _ in bringup.dead() if spec.name not in MAY_END.get(profile_name, set())]
        assert not dead, dead
    finally:
        bringup.stop()
        spinner.stop()
        probe.destroy_node()
