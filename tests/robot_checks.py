"""Checks on a running SimulatedRobot that several end-to-end suites share (sim and hil profiles)."""

from __future__ import annotations

import contextlib
import math
import socket

import rclpy

from clhero_core.angles import angular_distance
from clhero_harness.sim_session import SimulatedRobot


def assert_halted(robot: SimulatedRobot, since: float, within: float) -> None:
    """From since + within on (sim time), no leg turns on (the body may still rock on its compliant
    legs: the joint velocities are relative to it) and the chassis stays where it is."""
    robot.wait_sim_time(within + 0.6)
    start, end = since + within, since + within + 0.5
    legs = [sample for sample in list(robot.observer.legs) if start <= sample.time <= end]
    assert len(legs) > 10
    turned = max(angular_distance(a, b) for a, b in zip(legs[0].positions, legs[-1].positions))
    assert turned < math.radians(3.0), f"a leg turned {math.degrees(turned):.1f} deg after the halt"
    moved = math.hypot(robot.pose_at(end).x - robot.pose_at(start).x, robot.pose_at(end).y - robot.pose_at(start).y)
    assert moved < 0.01, f"the chassis moved {moved * 1000:.0f} mm after the halt"


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (a CAN hub of the test's own)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def hil_overrides(port: int, extra=()) -> list[str]:
    """The hil profile on a hub port of the test's own (tests may run beside a bring-up)."""
    return [f"can_hub.port={port}", f"sim_control_interface.port={port}", f"hw_control_interface.port={port}",
            *extra]


@contextlib.contextmanager
def simulated_stack(log_dir, real_time_factor: float, stand: bool = False, **robot_kwargs):
    """The sim profile up in a private rclpy context (standing, if asked); closed again afterwards."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    robot = SimulatedRobot(real_time_factor=real_time_factor, context=context, log_dir=log_dir, **robot_kwargs)
    try:
        robot.start()
        if stand:
            robot.stand_up()
        yield robot
    finally:
        robot.close()
        rclpy.shutdown(context=context)
