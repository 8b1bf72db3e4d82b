"""Shared test set-up: localhost-only DDS, a domain of the run's own, and ROS fixtures."""

from __future__ import annotations

import os

from clhero_core.ros_domains import run_domain

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
run_domain()  # the run's own safe domain, unless the caller chose one

import pytest  # noqa: E402
import suite_costs  # noqa: E402

#: The shared stack's ROS domain is this many after the run's (the gait study's jobs take the next few).
SHARED_STACK_DOMAIN_OFFSET = 50


@pytest.hookimpl(trylast=True)  # after pytest grouped the tests by their fixtures' parameters
def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config, items: list) -> None:
    """The borrowers of the shared stack run last, one module after another: the stack lives (paused
    between them) only while they run, not beside every other test (the order within stays)."""
    items.sort(key=lambda item: "shared_sim_stack" in item.fixturenames)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "slow: end-to-end tests with several processes (CI runs them all)")
    suite_costs.register(config)


@pytest.fixture
def ros_context():
    """A private rclpy context per test, so nodes of different tests never meet."""
    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context)
    yield context
    if context.ok():
        rclpy.shutdown(context=context)


@pytest.fixture(scope="session")
def shared_sim_stack(tmp_path_factory):
    """One `sim` profile stack for the end-to-end modules that can share it (each borrows it with
    robot_checks.borrowed: its real-time factor, a fresh start; paused between borrowers). It runs
    in a ROS domain of its own (claimed from SHARED_STACK_DOMAIN_OFFSET after the run's on, as the
    Dask workers of the studies claim theirs), so that the stacks other tests bring up meanwhile
    never meet it."""
    from robot_checks import simulated_stack

    from clhero_core.ros_domains import DomainClaim, neighbour_domain

    base = int(os.environ["ROS_DOMAIN_ID"])
    claim = DomainClaim(neighbour_domain(base, SHARED_STACK_DOMAIN_OFFSET), avoid=(base,))
    try:
        with simulated_stack(tmp_path_factory.mktemp("shared_sim_logs"), 2.0, odometry_topics=["legs_odom"],
                             domain_id=claim.domain) as robot:
            robot.observer.pause(True)
            yield robot
    finally:
        claim.release()
