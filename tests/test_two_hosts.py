"""The robot and its operator on two hosts: two network namespaces joined by a veth pair (the
test makes and removes them; clhero_harness.network_namespaces), the `sim` stack in the robot's, the control
terminal (in tmux, keys as a person types them), a pad and a cmd_vel source in the operator's;
plain discovery (SUBNET, multicast on the veth) and Fast DDS's discovery server. Judged by
MuJoCo's ground truth, read in the robot's namespace: the robot walks when ordered from the
operator's side; with the veth taken down mid-walk it has stopped (< 3 cm over 2 s) within the
robot-side timeout + 0.5 s; with the link back it stays still until ordered, then walks again.
The `hil` stack (emulated EPOS drives on the CAN hub, in the robot's namespace) with plain
discovery too."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time

import pytest

from clhero_bringup.discovery_server import DEFAULT_PORT as DISCOVERY_PORT
from clhero_harness.network_namespaces import RobotSide, TwoHosts, end, operator_environment, operator_stream, say
from clhero_harness.terminal_session import Tmux, control_terminal_path

pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("tmux") is None or shutil.which("ip") is None,
                                                   reason="needs tmux and iproute2")]

#: The robot side's timeouts (gait_controller.yaml operator_timeout_s; teleop_joy.yaml
#: joy_timeout_s; vel_interface.yaml cmd_vel_timeout_s) [s of simulation time].
ROBOT_TIMEOUT_S = {"terminal": 1.0, "pad": 0.5, "cmd_vel": 0.5}
STOPPED_M = 0.03
WALKING_M = 0.15
TIMEOUT_S = 90.0
#: Leg states (200 Hz) that one reader may have received before the other: 0.1 s of latency apart.
LATENCY_SLACK_MESSAGES = 20
FORWARD_PAD = ["--axis", "5=1.0", "--button", "6"]  # d-pad up with the enable button (pad_rumblepad2.yaml)


@pytest.fixture(scope="module")
def hosts():
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root")
    try:
        made = TwoHosts.create()
    except OSError as error:
        pytest.skip(str(error))
    yield made
    made.remove()


@pytest.fixture(scope="module", params=[("sim", "multicast"), ("sim", "discovery_server"), ("hil", "multicast")],
                ids=lambda param: "-".join(param))
def robot(request, hosts, tmp_path_factory):
    profile, discovery = request.param
    port = DISCOVERY_PORT if discovery == "discovery_server" else None
    side = RobotSide(hosts, tmp_path_factory.mktemp(f"robot_{profile}_{discovery}"), port, profile)
    yield side
    side.close()


@pytest.fixture(autouse=True)
def link_up_after(hosts):
    """The veth up again after each test, also one that failed while it was down: the next test
    on the same robot side starts joined."""
    yield
    hosts.link(True)


def assert_stops_on_link_loss(hosts: TwoHosts, robot: RobotSide, front_end: str) -> None:
    """The veth down mid-walk: stopped (< 3 cm over 2 s) from the robot-side timeout + 0.5 s on,
    all of simulation time (the robot side's timeouts are; the simulation runs below 1x when the
    machine is loaded)."""
    hosts.link(False)
    down = robot.sim_time()
    robot.wait_sim_time(down + ROBOT_TIMEOUT_S[front_end] + 0.5)
    moved = robot.moved_over(2.0)
    assert moved < STOPPED_M, f"{front_end}: moved {moved * 1000:.0f} mm over 2 s after the link went down"


def assert_still_after_the_link_returns(hosts: TwoHosts, robot: RobotSide, front_end: str) -> None:
    hosts.link(True)
    time.sleep(2.0)  # rediscovery, the streams' first samples (of the network: wall time)
    moved = robot.moved_over(2.0)
    assert moved < STOPPED_M, f"{front_end}: moved {moved * 1000:.0f} mm with the link back, before any order"


def test_the_terminal_on_the_operator_host_walks_the_robot_and_a_lost_link_stops_it(hosts, robot):
    environment = " ".join(f"{name}={value}" for name, value in operator_environment(hosts, robot).items())
    tmux = Tmux(f"ip netns exec {hosts.operator} env {environment} {control_terminal_path()}")
    try:
        # discovered, the robot hears the terminal, and its latched status (the patterns) has come too
        tmux.wait_for(r"patterns registered \| link: ok\]\s+key:", TIMEOUT_S)
        tmux.start_tripod()
        robot.wait_walked(WALKING_M)
        assert robot.ask("status")["walk_operator"].startswith("control_terminal@")
        assert_stops_on_link_loss(hosts, robot, "terminal")
        tmux.wait_for(r"link LOST: robot not heard")
        status = robot.ask("status")
        assert status["active"] == "" and "not heard for" in status["last_event"], status
        assert_still_after_the_link_returns(hosts, robot, "terminal")
        tmux.wait_for(r"patterns registered \| link: ok\]", 30.0)
        tmux.start_tripod()
        robot.wait_walked(WALKING_M)
    finally:
        tmux.close()
        robot.ask("stand")


def test_the_pad_on_the_operator_host_walks_the_robot_and_a_lost_link_stops_it(hosts, robot):
    pad = operator_stream(hosts, robot, "joy", *FORWARD_PAD)
    try:
        robot.wait_walked(WALKING_M)
        assert_stops_on_link_loss(hosts, robot, "pad")
        assert_still_after_the_link_returns(hosts, robot, "pad")  # the button still held: re-arm first
        say(pad, "release")  # all let go ...
        time.sleep(1.0)
        say(pad, "press")  # ... and pressed again
        robot.wait_walked(WALKING_M)
    finally:
        end(pad)
        robot.ask("stand")


def test_a_cmd_vel_source_on_the_operator_host_walks_the_robot_and_a_lost_link_stops_it(hosts, robot):
    source = operator_stream(hosts, robot, "cmd_vel", "--linear", "0.1")
    try:
        robot.wait_walked(WALKING_M)
        assert_stops_on_link_loss(hosts, robot, "cmd_vel")
        end(source)  # the planner gave up while the link was down
        assert_still_after_the_link_returns(hosts, robot, "cmd_vel")
        source = operator_stream(hosts, robot, "cmd_vel", "--linear", "0.1")
        robot.wait_walked(WALKING_M)
    finally:
        end(source)
        robot.ask("stand")


def test_a_recorder_on_the_operator_host_records_the_robot(hosts, robot, tmp_path):
    """`ros2 run clhero_bringup record` on another host of the graph: the robot's topics, whole,
    with the robot's nodes' parameters."""
    from clhero_bringup.processes import executable_path
    from clhero_core.recording.reader import read_recording
    from clhero_core.ros.messages import stamp_seconds
    from clhero_core.ros.recorded import decoded_on
    from clhero_harness.recorded_run import unheard_streams

    path = tmp_path / "operator_side.mcap"
    topics = ["/legs_state", "/ground_truth/odom", "/gait_manager_status", "/legs_odom"]
    command = [str(executable_path("clhero_bringup", "record")), "--ros-args", "-p", f"output:={path}",
               "-p", f"topics:=[{', '.join(topic.lstrip('/') for topic in topics)}]"]
    recorder = subprocess.Popen(TwoHosts.command(hosts.operator, command, operator_environment(hosts, robot)),
                                stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + TIMEOUT_S
        # Each topic is subscribed to once the recorder sees its publisher, one after another, and
        # heard once they have matched: each has messages in the file (read up to its last flush).
        while not (path.exists() and not unheard_streams(read_recording(path), topics, [])):
            assert recorder.poll() is None and time.monotonic() < deadline, "the recorder did not record"
            time.sleep(0.5)
        before = robot.ask("legs_received")
        assert robot.ask("walk")["ok"]
        robot.wait_walked(3 * WALKING_M)  # a few seconds: the readers' latencies are a small part
        after = robot.ask("legs_received")
    finally:
        os.killpg(recorder.pid, signal.SIGINT)
        recorder.wait(timeout=30)
        robot.ask("stand")
    recording = read_recording(path)
    assert recording.complete and recording.metadata["clhero.recording"]["host"]
    assert "clhero.parameters/sim_control_interface" in recording.metadata  # asked across the link
    assert recording.topics["/gait_manager_status"].count >= 1 and recording.topics["/legs_odom"].count > 20
    truth = [stamp_seconds(message.header.stamp) for _, message in decoded_on(recording, "/ground_truth/odom")]
    steps = [later - earlier for earlier, later in zip(truth, truth[1:])]
    assert len(truth) > 40 and max(steps) == pytest.approx(0.02, abs=1e-6)  # none lost on the link
    # The leg states the robot side received while it walked, all recorded on the operator's side
    # (both stamped on the machine's one wall clock; the two readers' latencies differ by a few).
    received = after["count"] - before["count"]
    recorded = sum(before["wall_ns"] <= log_time <= after["wall_ns"]
                   for log_time in recording.topics["/legs_state"].log_times_ns)
    assert received > 300 and recorded >= received - LATENCY_SLACK_MESSAGES, (recorded, received)
