"""SimulatedRobot's own life: it initialises rclpy when the caller has not, and a start that fails
stops every process it had started (and shuts its context down) before the error reaches the caller."""

from __future__ import annotations

import time
from dataclasses import replace

import pytest
import rclpy

from clhero_bringup.profiles import Bringup
from clhero_harness.sim_session import SimulatedRobot

pytestmark = pytest.mark.slow


def test_a_failed_start_stops_what_it_started(tmp_path):
    assert not rclpy.ok()


def test_a_start_whose_process_dies_fails_at_once_and_names_it(tmp_path):
    robot = SimulatedRobot(real_time_factor=1.0, log_dir=tmp_path)
    robot.bringup = Bringup(replace(robot.bringup.profile, processes=tuple(
        replace(spec, arguments=("--patterns", "no_such_pattern")) if spec.name == "gait_patterns" else spec
        for spec in robot.bringup.profile.processes)), tmp_path)
    started = time.monotonic()
    with pytest.raises(RuntimeError, match="gait_patterns .* ended with exit status 2"):
        robot.start(timeout=60.0)
    assert time.monotonic() - started < 30.0  # not the 60 s timeout: the death was seen
    assert not any(process.alive() for process in robot.bringup.processes.values())  # no rclpy.init() by the caller: the session makes a context of its own
    robot = SimulatedRobot(real_time_factor=1.0, patterns=["no_such_pattern"], log_dir=tmp_path)
    with pytest.raises(RuntimeError, match="no_such_pattern"):
        robot.start(timeout=3.0)
    processes = robot.bringup.processes
    assert set(processes) == {"sim_control_interface", "gait_pattern_interface", "legs_odometry", "robot_frames",
                              "clhero_vel_interface"}  # the loop's three entries in one process
    assert robot.bringup.process_of("gait_patterns") is processes["sim_control_interface"]
    assert not any(process.alive() for process in processes.values())
    assert robot.context is None and robot.observer is None and robot.orders is None
    assert not rclpy.ok()


def parameter_values(node, target: str, names: list[str]) -> list:
    """The values of a running node's parameters (its get_parameters service; [] for undeclared ones)."""
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = node.create_client(GetParameters, f"/{target}/get_parameters")
    try:
        assert client.wait_for_service(timeout_sec=10.0), target
        future = client.call_async(GetParameters.Request(names=names))
        deadline = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert future.done(), f"{target} did not answer"
        return [parameter_value_to_python(value) for value in future.result().values]
    finally:
        node.destroy_client(client)


def test_the_nodes_sharing_a_process_keep_their_own_parameters(tmp_path):
    with SimulatedRobot(real_time_factor=1.0, log_dir=tmp_path, in_step=False,
                        overrides=["command_interface.pattern_timeout_s=0.7"]) as robot:
        processes = robot.bringup.processes
        shared = robot.bringup.process_of("command_interface")
        assert shared is processes["sim_control_interface"] is robot.bringup.process_of("gait_patterns")
        node = robot.observer.node
        assert parameter_values(node, "sim_control_interface", ["use_sim_time", "lockstep_rate_hz"]) == [False, 100.0]
        assert parameter_values(node, "command_interface", ["use_sim_time", "pattern_timeout_s",
                                                            "state_relay_rate_hz"]) == [True, 0.7, 100.0]
        assert parameter_values(node, "alternating_tripod", ["use_sim_time", "lockstep"])[1] is True
        # nobody got another entry's: the simulation has no such parameters (an empty answer)
        assert parameter_values(node, "sim_control_interface", ["pattern_timeout_s", "state_relay_rate_hz"]) == []


def test_in_step_a_state_entered_at_the_held_tick_is_never_counted_whatever_its_float():
    """At a held tick the patterns' own entries of that tick may still be on the way: they are
    left out, compared in nanoseconds (252 + 0.07 is below 252070000000 * 1e-9 as floats), so
    that a decision never depends on whether they had arrived."""
    from types import SimpleNamespace

    from clhero_core.ros.messages import stamp_seconds
    from builtin_interfaces.msg import Time
    from clhero_harness.sim_records import StateEntry
    at_the_tick = stamp_seconds(Time(sec=252, nanosec=70_000_000))
    assert at_the_tick < 252_070_000_000 * 1e-9  # the float trap itself
    entries = [StateEntry(stamp_seconds(Time(sec=252, nanosec=50_000_000)), "alternating_tripod", 3),
               StateEntry(at_the_tick, "alternating_tripod", 3)]
    held = SimpleNamespace(_lockstep=SimpleNamespace(horizon_ns=252_070_000_000),
                           observer=SimpleNamespace(state_entries=entries))
    assert [entry.time for entry in SimulatedRobot.entries(held, "alternating_tripod", 3)] == [entries[0].time]
    held._lockstep.horizon_ns = 252_070_000_001  # a nanosecond later, the tick's entry is before it
    assert len(SimulatedRobot.entries(held, "alternating_tripod", 3)) == 2
    free = SimpleNamespace(_lockstep=None, observer=SimpleNamespace(state_entries=entries))
    assert len(SimulatedRobot.entries(free, "alternating_tripod", 3, since=252.06)) == 1
