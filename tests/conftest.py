"""Shared test set-up: localhost-only DDS, a domain of the run's own, and ROS fixtures."""

from __future__ import annotations

import os
import random

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(100, 199)))

import pytest  # noqa: E402


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "slow: end-to-end tests with several processes (CI runs them all)")


@pytest.fixture
def ros_context():
    """A private rclpy context per test, so nodes of different tests never meet."""
    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context)
    yield context
    if context.ok():
        rclpy.shutdown(context=context)
