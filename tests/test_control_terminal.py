"""control_terminal as a person uses it: in a real terminal (tmux), against the stack on MuJoCo,
judged by the ground truth: start the walk, pause, continue, stop, drive with the keys, quit; and
a terminal that dies mid-walk (its operator heartbeat falls silent) stops the robot."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest
from robot_checks import assert_halted, borrowed, domain_environment

from clhero_harness.sim_session import SimulatedRobot
from clhero_harness.terminal_session import Tmux, control_terminal_path

pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux")]

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 60.0
#: The gait pattern interface's operator_timeout_s (gait_controller.yaml) [s].
OPERATOR_TIMEOUT_S = 1.0


def terminal_session(robot: SimulatedRobot, status_file: Path) -> Tmux:
    environment = " ".join(f"{name}={value}" for name, value in domain_environment(robot).items())
    tmux = Tmux(f"env {environment} {ROOT / 'scripts' / 'with_env.sh'} {control_terminal_path()}; "
                f"echo $? > {status_file}")
    tmux.status_file = status_file
    return tmux


@pytest.fixture(scope="module")
def robot(shared_sim_stack):
    with borrowed(shared_sim_stack, 2.0, in_step=False) as robot:  # fed on wall time
        yield robot


@pytest.fixture
def stack(tmp_path, robot):
    tmux = terminal_session(robot, tmp_path / "exit_status")
    yield robot, tmux
    tmux.close()


def start_walk(robot: SimulatedRobot, tmux: Tmux) -> float:
    """The tripod ordered from the terminal; the sim time of the order."""
    since = robot.sim_time()
    tmux.start_tripod()
    tmux.wait_for(r"ok: ")
    assert robot.wait_until(lambda: walked_since(robot, since) > 0.3, TIMEOUT_S), "the robot did not walk"
    return since


def walked_since(robot: SimulatedRobot, since: float) -> float:
    return robot.pose_at(since).moved_to(robot.latest_pose())[0]


def test_the_terminal_starts_pauses_continues_stops_drives_and_quits(stack):
    robot, tmux = stack
    tmux.wait_for(r"patterns registered \| link: ok\]\s+key:")  # the robot hears this operator
    tmux.keys("6")  # a line cancelled with Ctrl-C: nothing sent, the menu goes on
    tmux.wait_for(r"number \(Enter = cancel\):")
    tmux.keys("C-c")
    tmux.wait_for(r"\^C\s+cancelled")
    start_walk(robot, tmux)
    assert robot.orders.status().walk_operator_id.startswith("control_terminal@")

    tmux.keys("3")
    tmux.wait_for(r"pause alternating_tripod\? \[y/n\]")
    tmux.keys("y")
    tmux.wait_for(r"PAUSED")
    assert_halted(robot, since=robot.sim_time(), within=0.2)

    since = robot.sim_time()
    tmux.keys("4", "y")
    assert robot.wait_until(lambda: walked_since(robot, since) > 0.15, TIMEOUT_S), "it did not walk on"

    tmux.keys("2", "y")
    assert robot.orders.wait_for_status(lambda s: s.active_pattern == "", 20.0)
    tmux.wait_for(r"\[active: none")

    since = robot.sim_time()
    tmux.keys("d", "w", "w", "w", "w")  # 0.1 m/s on cmd_vel
    tmux.wait_for(r"linear.x \+0.100 m/s")
    assert robot.wait_until(lambda: walked_since(robot, since) > 0.15, TIMEOUT_S), "drive mode did not walk"
    tmux.keys("x")  # leave drive mode: cmd_vel zero, the cmd_vel interface stands the robot up
    tmux.wait_for(r"left drive mode")
    assert robot.orders.wait_for_status(lambda s: s.active_pattern == "stand_up", 20.0)

    tmux.keys("q")
    tmux.wait_for(r"bye")
    deadline = time.monotonic() + 20.0
    while not tmux.status_file.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert tmux.status_file.read_text().strip() == "0", tmux.screen()  # it ended by itself, exit status 0


def test_a_terminal_that_dies_mid_walk_stops_the_robot_and_nothing_moves_until_ordered(stack):
    robot, tmux = stack
    tmux.wait_for(r"patterns registered \| link: ok\]\s+key:")
    start_walk(robot, tmux)
    tmux.kill_pane()
    killed = time.monotonic()
    # within operator_timeout_s + 0.5 s of the kill the robot has stopped: < 3 cm over the next 2 s
    time.sleep(max(0.0, killed + OPERATOR_TIMEOUT_S + 0.5 - time.monotonic()))
    since = robot.sim_time()
    assert robot.wait_sim_time(2.0)
    assert abs(walked_since(robot, since)) < 0.03, f"walked {walked_since(robot, since):.3f} m after the kill"
    status = robot.orders.wait_for_status(lambda s: s.active_pattern == "", 5.0)
    assert status is not None and "not heard for" in status.last_event and status.walk_operator_id == ""
    since = robot.sim_time()
    assert robot.wait_sim_time(2.0)
    assert abs(walked_since(robot, since)) < 0.03  # the legs hold: nothing walks on
