"""Checks on a running SimulatedRobot that several end-to-end suites share (sim and hil profiles)."""

from __future__ import annotations

import contextlib
import math
import os
import socket
import sys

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
def simulated_stack(log_dir, real_time_factor: float, stand: bool = False, domain_id=None, **robot_kwargs):
    """The sim profile up in a private rclpy context (standing, if asked; in a ROS domain of its
    own, if given); closed again afterwards."""
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    robot = SimulatedRobot(real_time_factor=real_time_factor, context=context, log_dir=log_dir,
                           domain_id=domain_id, **robot_kwargs)
    try:
        robot.start()
        if stand:
            robot.stand_up()
        yield robot
    finally:
        robot.close()
        rclpy.shutdown(context=context)


#: Sim time a borrower of the shared stack lets pass on leaving and on arriving [s]: past the
#: cmd_vel interface's silence (0.5 s of sim time), whose stand_up would otherwise come in the next
#: borrower's walk (the interface's clock stops while the stack is paused).
SETTLE_S = 1.0


def domain_environment(robot: SimulatedRobot) -> dict[str, str]:
    """The environment a process started beside a robot needs to reach it (its ROS domain)."""
    domain = robot.domain_id if robot.domain_id is not None else os.environ["ROS_DOMAIN_ID"]
    return {"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


@contextlib.contextmanager
def borrowed(robot: SimulatedRobot, real_time_factor: float, stand: bool = False, in_step: bool = True):
    """The shared sim-profile stack (conftest's shared_sim_stack) for one module: running at its
    real-time factor, nothing active, the e-stop released, lying at the origin (standing, if
    asked); paused again afterwards, so that it costs the modules in between nothing. in_step
    False: this process stays out of the lockstep barrier meanwhile (a module that feeds the
    stack on wall time: a terminal, a pad)."""
    robot.observer.pause(False)
    robot.observer.set_real_time_factor(real_time_factor)
    if not in_step:
        robot.let_go()
    try:
        robot.wait_sim_time(SETTLE_S)  # what a front end of the last borrower left pending runs out first
        fresh_start(robot)
        if stand:
            robot.stand_up()
        yield robot
    finally:
        robot.wait_sim_time(SETTLE_S)
        stop_whatever_is_active(robot)
        robot.rejoin()
        robot.observer.pause(True)


def stop_whatever_is_active(robot: SimulatedRobot) -> None:
    status = robot.orders.status()
    if status is not None and status.active_pattern:
        assert robot.orders.stop(status.active_pattern).ok


def fresh_start(robot: SimulatedRobot) -> float:
    """Nothing active, e-stop released, no drive in fault (hil), the robot lying at the origin;
    returns the sim time."""
    stop_whatever_is_active(robot)
    robot.orders.set_emergency_stop(False)
    if robot.bringup.profile.name == "hil":  # a fault a test before left stays in that test
        reset = robot.observer.reset_drive_faults()
        assert reset.success, reset.message
        if "(0 of" not in reset.message:
            print(f"fresh start: {reset.message}", file=sys.stderr)
    assert robot.observer.set_pose(0.0, 0.0, 0.0, [math.pi] * 6).ans == 0
    robot.wait_sim_time(0.3)
    return robot.sim_time()
