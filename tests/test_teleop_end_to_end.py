"""The pad through the full chain on MuJoCo: Joy messages into clhero_teleop_joy (its own
process) move the simulated robot: press walks, release pauses, press again continues, a pad
that falls silent while held pauses, malformed Joy moves nothing; and joy_publisher without a
pad library says what it needs."""

from __future__ import annotations

import math
import subprocess
import time

import pytest
from robot_checks import assert_halted, borrowed, domain_environment
from sensor_msgs.msg import Joy

from clhero_bringup.processes import NodeProcess, executable_path
from clhero_harness.sim_session import RepeatingPublisher, SimulatedRobot

ENABLE, DPAD_VERTICAL = 6, 5
TIMEOUT_S = 60.0


def joy(axes: dict | None = None, buttons=(), arrays=(6, 12)) -> Joy:
    """A pad reading with arrays of the given sizes."""
    message = Joy()
    message.axes = [float((axes or {}).get(index, 0.0)) for index in range(arrays[0])]
    message.buttons = [1 if index in buttons else 0 for index in range(arrays[1])]
    return message


@pytest.fixture(scope="module")
def stack(tmp_path_factory, shared_sim_stack):
    logs = tmp_path_factory.mktemp("teleop_logs")
    with borrowed(shared_sim_stack, 2.0, in_step=False) as robot:  # fed on wall time
        teleop = NodeProcess.executable("clhero_teleop", "clhero_teleop_joy", log_path=logs / "teleop.log",
                                        environment=domain_environment(robot))
        source = RepeatingPublisher(Joy, "joy", robot.context, period_s=0.05, node_name="joy_test_source")  # 20 Hz
        yield robot, source
        source.close()
        teleop.stop()


def walked_since(robot: SimulatedRobot, since: float) -> float:
    return robot.pose_at(since).moved_to(robot.latest_pose())[0]


@pytest.mark.slow
def test_press_walks_release_pauses_press_continues_and_silence_pauses(stack):
    robot, source = stack
    since = robot.sim_time()
    source.hold(joy({DPAD_VERTICAL: 1.0}, [ENABLE]))
    assert robot.orders.wait_for_status(lambda s: s.active_pattern == "alternating_tripod", 20.0)
    assert robot.wait_until(lambda: walked_since(robot, since) > 0.2, TIMEOUT_S), "pressing did not walk"

    source.hold(joy({}, [ENABLE]))  # released
    assert robot.orders.wait_for_status(lambda s: s.paused, 10.0)
    assert_halted(robot, since=robot.sim_time(), within=0.2)

    since = robot.sim_time()
    source.hold(joy({DPAD_VERTICAL: 1.0}, [ENABLE]))
    assert robot.orders.wait_for_status(lambda s: s.active_pattern == "alternating_tripod" and not s.paused, 10.0)
    assert robot.wait_until(lambda: walked_since(robot, since) > 0.1, TIMEOUT_S), "pressing again did not walk on"

    source.silence()  # the pad drops out with the button held
    silent_from = time.monotonic()
    assert robot.orders.wait_for_status(lambda s: s.paused, 10.0)
    assert time.monotonic() - silent_from < 2.0  # 0.5 s timeout + a tick, with a loaded machine's margin
    assert_halted(robot, since=robot.sim_time(), within=0.2)


@pytest.mark.slow
def test_malformed_joy_and_no_enable_button_move_nothing(stack):
    robot, source = stack
    robot.orders.stop(robot.orders.status().active_pattern or "alternating_tripod")
    for axes, buttons, arrays in (({}, (), (0, 0)), ({DPAD_VERTICAL: math.nan}, [ENABLE], (6, 12)),
                                  ({DPAD_VERTICAL: 1.0}, (), (6, 12)), ({DPAD_VERTICAL: 1.0}, [ENABLE], (6, 3))):
        source.hold(joy(axes, buttons, arrays))
        time.sleep(0.5)
    source.silence()
    assert robot.orders.status().active_pattern == ""
    assert_halted(robot, since=robot.sim_time() - 1.0, within=0.0)


def test_joy_publisher_without_evdev_says_what_it_needs():
    try:
        import evdev  # noqa: F401
        pytest.skip("evdev is installed here: the message is for machines without it")
    except ImportError:
        pass
    result = subprocess.run([str(executable_path("clhero_teleop", "joy_publisher"))], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2 and "pip install evdev" in result.stderr and "joy_node" in result.stderr
