"""Recordings of real runs: the main job's recording read back by an independent reader (rosbags),
the analyses again from it (walk_report --from, the odometry replay, the cmd_vel tracking), the
recorder counted against a publisher at 200 Hz, killed with SIGKILL, on a full disk, and in the
bring-up. The recorder runs as a process of its own: every test but the bring-up's order and
recording_info's summary is slow."""

from __future__ import annotations

import contextlib
import json
import pathlib
import subprocess
import sys
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from clhero_bringup.processes import NodeProcess
from clhero_bringup.profiles import load_profile, main as bringup_main
from clhero_core.recording.reader import read_recording, repair
from clhero_core.ros.recorded import decoded_on
from clhero_core.ros.spinning import SpinThread

#: The main job's topics, their types, and the stamp step of those the simulation publishes on a
#: fixed schedule (sim time): a recording missing one message shows a longer step.
MAIN_JOB_TOPICS = {
    "/legs_state": ("clhero_msgs/msg/LegState", 0.005), "/ground_truth/odom": ("nav_msgs/msg/Odometry", 0.02),
    "/imu": ("sensor_msgs/msg/Imu", 0.02), "/joint_states": ("sensor_msgs/msg/JointState", 0.02),
    "/legs_command": ("clhero_msgs/msg/LegCommand", None), "/legs_odom": ("nav_msgs/msg/Odometry", None),
    "/legs_odom/thesis": ("nav_msgs/msg/Odometry", None), "/pattern_state": ("clhero_msgs/msg/PatternState", None),
    "/gait_manager_status": ("clhero_msgs/msg/GaitManagerStatus", None),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", None), "/clock": ("rosgraph_msgs/msg/Clock", 0.02),
    "/legs_odometry/resets": ("geometry_msgs/msg/PoseStamped", None),
    "/walk_report/events": ("std_msgs/msg/String", None),
    "/operator_link": ("clhero_msgs/msg/OperatorLink", None),  # best effort: recorded only if matched so
    "/emergency_stop_active": ("std_msgs/msg/Bool", None),  # latched once at start: only if subscribed so
}
SHORT_MAIN_JOB = ("import sys, math; import clhero_harness.walk_report as job; job.CYCLES = 2; "
                  "job.TURN_ANGLE_RAD = math.radians(45); job.UNRENDERED_PROFILES = ('sim', 'hil'); "
                  "job.main(sys.argv[1:])")


def walk_report(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", SHORT_MAIN_JOB, *args], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def main_job(tmp_path_factory):
    """A short main job (2 tripod cycles, a 45 deg turn, no rendering): its output folder."""
    output = tmp_path_factory.mktemp("main_job")
    result = walk_report("--output", str(output))
    assert result.returncode == 0, result.stdout + result.stderr
    return output


@pytest.mark.slow
def test_the_main_jobs_recording_reads_back_with_rosbags(main_job):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    with Reader(main_job / "walk.mcap") as bag:
        connections = {connection.topic: connection for connection in bag.connections}
        for topic, (type_name, _) in MAIN_JOB_TOPICS.items():
            assert topic in connections, f"{topic} not recorded"
            assert connections[topic].msgtype == type_name
            assert connections[topic].msgcount > 0, topic
            assert connections[topic].msgdef.data.strip(), f"{topic}: no message definition"
            assert connections[topic].ext.offered_qos_profiles, topic
        for connection in bag.connections:
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        last_log, stamps = {}, {topic: [] for topic in MAIN_JOB_TOPICS}
        for connection, log_time, raw in bag.messages():
            assert log_time >= last_log.get(connection.topic, 0), f"{connection.topic}: log time went back"
            last_log[connection.topic] = log_time
            message = store.deserialize_cdr(raw, connection.msgtype)  # every message decodes from its definition
            stamp = getattr(message, "clock", None) or getattr(getattr(message, "header", None), "stamp", None)
            if connection.topic in stamps and stamp is not None:
                stamps[connection.topic].append(stamp.sec + stamp.nanosec * 1e-9)
    for topic, (_, step) in MAIN_JOB_TOPICS.items():
        if step is not None:  # every message the simulation published between the first and the last
            # (the first lockstep tick is published again until the stack answers it: once each)
            unique = [stamp for index, stamp in enumerate(stamps[topic]) if not index or stamp != stamps[topic][index - 1]]
            steps = [after - before for before, after in zip(unique, unique[1:])]
            assert max(steps) == pytest.approx(step, abs=1e-6) and min(steps) == pytest.approx(step, abs=1e-6), topic
    recording = read_recording(main_job / "walk.mcap")
    assert recording.complete
    assert recording.metadata["clhero.recording"]["profile"] == "sim"
    assert recording.metadata["clhero.parameters/sim_control_interface"]["leg_shape"] == "c160"
    assert "rosbag2" in recording.metadata


@pytest.mark.slow
def test_walk_report_from_the_recording_equals_the_live_report(main_job, tmp_path):
    result = walk_report("--from", str(main_job / "walk.mcap"), "--output", str(tmp_path))
    assert result.returncode == 0, result.stdout + result.stderr
    live = json.loads((main_job / "report.json").read_text())
    again = json.loads((tmp_path / "report.json").read_text())
    for key in ("walk", "turn", "final", "sim_time_s", "odometry"):
        assert again[key] == live[key], key
    assert live["walk"]["cycles"] == 2 and (tmp_path / "walk_plot.png").stat().st_size > 10_000


@pytest.mark.slow
def test_the_odometry_replay_equals_what_the_node_published(main_job):
    from clhero_odom.replay import agreement, first_reset_time, recorded_estimates, recorded_parameters, replay

    recording = read_recording(main_job / "walk.mcap")
    parameters = recorded_parameters(recording)
    assert parameters.method_names == ["arc", "thesis"]
    replayed = replay(recording, parameters)
    since = first_reset_time(recording)
    assert since > 0.0
    for name, topic in (("arc", "/legs_odom"), ("thesis", "/legs_odom/thesis")):
        recorded = recorded_estimates(recording, topic)
        match = agreement(replayed[name], recorded, since)
        assert match.compared == len([pose for pose in recorded if pose.time > since]) > 100
        assert match.only_replayed == 0 and match.only_recorded == 0
        assert match.max_position_difference_m <= 1e-12 and match.max_yaw_difference_rad <= 1e-12
    changed = replay(recording, parameters.__class__(**{**vars(parameters), "leg_stiffness": 4000.0}))
    assert agreement(changed["arc"], recorded_estimates(recording, "/legs_odom"), since).max_position_difference_m \
        > 1e-4  # a replay with other parameters computes something else: the equality above is not a copy


@pytest.mark.slow
def test_cmd_vel_tracking_from_the_recording_equals_the_live_figures(tmp_path):
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
    import vel_tracking

    from clhero_harness.sim_session import CmdVelStream, SimulatedRobot

    path = tmp_path / "vel.mcap"
    # The twists come on wall time: the stack free running, as a person drives it. Live, a cycle's
    # last phase entry can arrive before the ground truth stamped with its time; the live figure
    # waits for it (SimulatedRobot.pose_at), else it came out one sample short of the recording's.
    with SimulatedRobot(real_time_factor=2.0, log_dir=tmp_path / "logs", recording=path,
                        free_running=True) as robot:
        stream = CmdVelStream(robot.context)
        try:
            robot.stand_up()
            live = [vel_tracking.measure(robot, stream, linear, angular, 1)
                    for linear, angular in ((0.10, 0.0), (0.15, 0.0), (0.0, 0.3))]
        finally:
            stream.close()
    again = vel_tracking.cases_from_recording(path, cycles=lambda kind, linear, angular: 1)
    assert again["forward"] == live[:2] and again["turn"] == live[2:]
    # It walked, faster for more, and turned: the figures mean something.
    assert 0.05 < live[0]["speed"] < live[1]["speed"] and live[2]["yaw_rate"] > 0.15


# ----------------------------------------------------------------- the recorder alone
class Counter:
    """A node publishing "0", "1", ... on /burst at `rate_hz` (reliable, as legs_state)."""

    def __init__(self, context, rate_hz: float = 200.0) -> None:
        self.node = rclpy.create_node("burst_publisher", context=context)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        self.publisher = self.node.create_publisher(String, "/burst", qos)
        self.period = 1.0 / rate_hz
        self.sent = 0

    def wait_for_recorder(self, timeout: float = 20.0) -> None:
        deadline = time.monotonic() + timeout
        while self.publisher.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "the recorder did not subscribe"
            time.sleep(0.05)

    def publish(self, count: int) -> None:
        start = time.monotonic()
        for _ in range(count):
            self.publisher.publish(String(data=str(self.sent)))
            self.sent += 1
            time.sleep(max(0.0, start + self.sent * self.period - time.monotonic()))


def recorder(path, log, *options: str) -> NodeProcess:
    return NodeProcess.executable("clhero_bringup", "record", ["-p", f"output:={path}", "-p", "topics:=[/burst]",
                                                               "-p", "flush_period_s:=0.2", *options], log_path=log)


@contextlib.contextmanager
def burst_rig(context, path, log, *recorder_options: str, rate_hz: float = 200.0):
    """A recorder process writing `path` from a Counter's /burst; both ended on leaving."""
    process = recorder(path, log, *recorder_options)
    counter = Counter(context, rate_hz)
    try:
        counter.wait_for_recorder()
        yield process, counter
    finally:
        process.stop(timeout=15.0)
        counter.node.destroy_node()


def burst_numbers(path, padding: int = 0) -> list[int]:
    return [int(message.data[:len(message.data) - padding])
            for _, message in decoded_on(read_recording(path), "/burst")]


@pytest.mark.slow
def test_the_recorder_keeps_every_message_of_a_200_hz_publisher(ros_context, tmp_path):
    path = tmp_path / "burst.mcap"
    with burst_rig(ros_context, path, tmp_path / "recorder.log") as (process, counter):
        counter.publish(1000)
        time.sleep(1.0)
    assert process.returncode == 0, (tmp_path / "recorder.log").read_text()
    assert burst_numbers(path) == list(range(1000))
    recording = read_recording(path)
    assert recording.complete and recording.topics["/burst"].rate_hz == pytest.approx(200.0, rel=0.2)


def recorder_statuses(reports: list[DiagnosticArray]) -> list:
    return [status for array in list(reports) for status in array.status if status.name == "clhero/recorder"]


@pytest.mark.slow
def test_the_recorders_status_names_a_topic_with_a_publisher_it_cannot_hear(ros_context, tmp_path):
    """Subscribed is not yet recording: a best-effort publisher beside the reliable one the
    recorder subscribed for is never matched, and the status says so until it is gone."""
    reports: list[DiagnosticArray] = []
    with burst_rig(ros_context, tmp_path / "status.mcap", tmp_path / "recorder.log",
                   "-p", "diagnostics_period_s:=0.2") as (process, counter):
        counter.node.create_subscription(DiagnosticArray, "/diagnostics", reports.append, 10)
        spinner = SpinThread([counter.node])
        try:
            def latest(condition) -> object:
                deadline = time.monotonic() + 10.0
                while not (recorder_statuses(reports) and condition(recorder_statuses(reports)[-1])):
                    assert time.monotonic() < deadline, [status.message for status in recorder_statuses(reports)]
                    time.sleep(0.05)
                return recorder_statuses(reports)[-1]

            matched = latest(lambda status: True)
            assert matched.message == "recording 1 topics" and matched.level == matched.OK, matched.message
            unheard_publisher = counter.node.create_publisher(String, "/burst", QoSProfile(
                depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST))
            unmatched = latest(lambda status: "not matched" in status.message)
            assert unmatched.message == "recording 1 topics, 1 not matched with every publisher"
            assert {value.key: value.value for value in unmatched.values}["not_matched"] == "/burst"
            counter.node.destroy_publisher(unheard_publisher)
            again = latest(lambda status: "not matched" not in status.message)
            assert {value.key: value.value for value in again.values}["not_matched"] == ""
        finally:
            spinner.stop()


@pytest.mark.slow
def test_a_recorder_killed_mid_run_leaves_a_file_with_everything_flushed(ros_context, tmp_path):
    path = tmp_path / "killed.mcap"
    with burst_rig(ros_context, path, tmp_path / "recorder.log") as (process, counter):
        counter.publish(600)  # 3 s at 200 Hz: about 15 flushes
        process.kill()  # SIGKILL: no clean-up at all
    recording = read_recording(path)
    assert not recording.complete
    numbers = burst_numbers(path)
    assert numbers == list(range(len(numbers)))  # a whole prefix: nothing lost before the last flush
    assert len(numbers) >= 300  # at most the last flush period (0.2 s here, on a loaded machine more) lost
    repair(path)
    from rosbags.rosbag2 import Reader
    with Reader(path) as bag:
        assert bag.message_count == len(numbers)


@pytest.fixture
def tiny_disk(tmp_path):
    """A 256 kB tmpfs (root only; skipped where mounting is refused)."""
    folder = tmp_path / "tiny"
    folder.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(folder)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    yield folder
    subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.mark.slow
def test_a_full_disk_is_reported_and_the_recorder_runs_on(ros_context, tmp_path, tiny_disk):
    path = tiny_disk / "full.mcap"
    padding = "x" * 2000
    reports: list[DiagnosticArray] = []
    with burst_rig(ros_context, path, tmp_path / "recorder.log", "-p", "compression:=none") as (process, counter):
        counter.node.create_subscription(DiagnosticArray, "/diagnostics", reports.append, 10)
        spinner = SpinThread([counter.node])
        try:
            for _ in range(400):  # 800 kB into 256 kB
                counter.publisher.publish(String(data=str(counter.sent) + padding))
                counter.sent += 1
                time.sleep(0.0025)
            deadline = time.monotonic() + 10.0
            while not any(status.name == "clhero/recorder" and status.level == status.ERROR
                          for array in list(reports) for status in array.status):
                assert time.monotonic() < deadline, "no ERROR from the recorder on /diagnostics"
                time.sleep(0.1)
            assert process.alive()
        finally:
            spinner.stop()
    error = next(status for array in reports for status in array.status if status.level == status.ERROR)
    assert "ENOSPC" in error.message
    log = (tmp_path / "recorder.log").read_text()
    assert "recording stopped" in log and process.returncode == 0
    numbers = burst_numbers(path, padding=len(padding))
    assert numbers == list(range(len(numbers))) and numbers  # the flushed part is whole


def test_the_recorder_runs_first_and_its_death_does_not_stop_the_robot(tmp_path):
    profile = load_profile("sim").with_discovery_server(11811).with_recording(tmp_path / "run.mcap", ["legs_state"])
    names = [process.name for process in profile.processes]
    assert names[:2] == ["discovery_server", "recorder"]
    recorder_spec = profile.processes[1]
    assert not recorder_spec.required and recorder_spec.parameters["topics"] == ["legs_state"]
    assert recorder_spec.parameters["output"] == str(tmp_path / "run.mcap")
    assert bringup_main(["sim", "--topics", "legs_state"]) == 2  # --topics alone records nothing: refused


@pytest.mark.slow
def test_the_recorder_refuses_to_overwrite_a_recording_and_says_why(tmp_path):
    path = tmp_path / "earlier.mcap"
    path.write_bytes(b"an earlier run")
    process = recorder(path, tmp_path / "recorder.log")
    process.process.wait(timeout=30)
    assert process.returncode == 1 and path.read_bytes() == b"an earlier run"
    log = (tmp_path / "recorder.log").read_text()
    assert "never overwrites" in log and "Traceback" not in log
    bad = recorder(tmp_path / "new.mcap", tmp_path / "bad.log", "-p", "compression:=brotli")
    bad.process.wait(timeout=30)
    assert bad.returncode == 1 and "compression 'brotli'" in (tmp_path / "bad.log").read_text()


@pytest.mark.slow
def test_a_recording_that_is_no_recording_is_refused_clearly(tmp_path):
    from clhero_bringup.recording_info import main as info_main

    path = tmp_path / "notes.mcap"
    path.write_text("not a recording")
    with pytest.raises(SystemExit) as ended:
        info_main([str(path)])
    assert ended.value.code == 2
    result = walk_report("--from", str(path), "--output", str(tmp_path / "out"))
    assert result.returncode == 2 and "walk_report --from" in result.stderr


def test_recording_info_shows_topics_rates_and_gaps(tmp_path, capsys):
    from clhero_bringup.recording_info import main as info_main
    from test_recording_core import writer_with_states

    path = tmp_path / "run.mcap"
    writer, topic = writer_with_states(path, 100)
    for index in range(100, 200):  # after a 2 s silence
        writer.write(topic, 3_000_000_000 + index * 5_000_000, 0, b"\x00\x01\x00\x00" + bytes(60))
    writer.close()
    info_main([str(path), "--gaps"])
    shown = capsys.readouterr().out
    assert "Messages:          200" in shown and "complete" in shown
    assert "/legs_state" in shown and "clhero_msgs/msg/LegState" in shown
    assert "silent 2.005 s from 0.495 s" in shown
