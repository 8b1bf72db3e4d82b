"""A worker thread that dies is heard: the physics loop, the EPOS master's cycle, its reconfiguration
worker and python-can's notifier end with their owner told (clhero_core.threads), the node's
process exits non-zero naming the thread (clhero_core.ros.spinning.process_failure), and the
drives stop; the master stays whole while drives reboot again and again during a walk."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time

import pytest
from chain_helpers import wait_until

from clhero_core.threads import describe_failure, start_guarded
from clhero_hw_control.cia402 import DriveState
from clhero_hw_control.drive_cycle import Homing

from test_hw_bus import Rig, command, wait_for


def test_a_guarded_thread_hands_its_death_to_its_owner_and_a_clean_end_is_no_failure():
    failures: list[tuple[str, BaseException]] = []

    def dies() -> None:
        raise RuntimeError("the physics diverged")

    start_guarded(dies, "physics", lambda name, error: failures.append((name, error))).join(2.0)
    start_guarded(lambda: None, "clean", lambda name, error: failures.append((name, error))).join(2.0)
    assert [(name, str(error)) for name, error in failures] == [("physics", "the physics diverged")]
    assert describe_failure(*failures[0]) == "thread physics died: RuntimeError: the physics diverged"


def test_a_node_process_whose_worker_thread_dies_exits_non_zero_naming_it(tmp_path):
    """A real node process (run_node_main): its guarded thread dies, the process ends by itself
    with exit status 1, the thread named on stderr, its traceback in the log."""
    script = tmp_path / "dying_node.py"
    script.write_text(textwrap.dedent('''
        import time
        from rclpy.node import Node
        from clhero_core.ros.spinning import process_failure, run_node_main
        from clhero_core.threads import start_guarded

        class Dying(Node):
            def __init__(self):
                super().__init__("dying_node")
                halted = lambda: print("HALTED", flush=True)
                start_guarded(self.work, "worker", process_failure(self, halted))

            def work(self):
                time.sleep(0.5)
                raise ValueError("bad state")

        run_node_main(Dying)
    '''))
    started = time.monotonic()
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=30)
    assert result.returncode == 1, (result.returncode, result.stderr[-2000:])
    assert "dying_node: thread worker died: ValueError: bad state" in result.stderr
    assert "Traceback" in result.stderr and "HALTED" in result.stdout
    assert time.monotonic() - started < 20.0


def test_the_simulation_node_ends_when_its_physics_thread_dies(ros_context, monkeypatch):
    from rclpy.parameter import Parameter

    from clhero_core.ros import spinning
    from clhero_sim_control.sim_control_interface import SimControlInterfaceNode

    monkeypatch.setattr(spinning, "_FAILURES", [])
    simulation = SimControlInterfaceNode(context=ros_context, parameter_overrides=[
        Parameter("real_time_factor", value=0.0), Parameter("start_paused", value=True)])
    try:
        def diverged(count: int = 1) -> None:
            raise FloatingPointError("mj_step: simulation unstable")

        monkeypatch.setattr(simulation.simulation, "step", diverged)
        simulation.get_parameter("real_time_factor")
        simulation._paused = False  # the physics thread steps: and dies
        assert wait_until(lambda: not ros_context.ok(), 5.0)  # the process' context ends: its spin loop returns
        assert spinning.process_failures() == [
            "sim_control_interface: thread mujoco died: FloatingPointError: mj_step: simulation unstable"]
    finally:
        simulation.destroy_node()


@pytest.fixture
def started_rig():
    """Makes started rigs whose master reports its dead threads into a list: (rig, failures)."""
    made = []

    def make():
        rig = Rig()
        failures: list[str] = []
        rig.master.on_thread_failure = lambda name, error: failures.append(describe_failure(name, error))
        made.append(rig)
        rig.master.start()
        return rig, failures

    return make


def test_a_dead_master_cycle_is_reported_and_the_drives_quick_stop(started_rig):
    rig, failures = started_rig()
    try:
        rig.master.command(command(False, 0.0, 2.0))
        assert wait_for(lambda: all(abs(v - 2.0) < 0.05 for v in rig.model.velocities))

        def broken_cycle(now: float) -> None:
            raise OSError("CAN interface went down")

        rig.master._cycle = broken_cycle
        assert wait_for(lambda: failures == ["thread epos-cycle died: OSError: CAN interface went down"])
        # nothing commands them any more: their watch of the PC's heartbeat stops them
        assert wait_for(lambda: all(abs(v) < 0.05 for v in rig.model.velocities),
                        rig.master.settings.pc_heartbeat_timeout_s + 2.0)
        assert all(drive.machine.state is not DriveState.OPERATION_ENABLED for drive in rig.emulator.drives.values())
    finally:
        rig.close()


def test_a_dead_notifier_is_reported(started_rig):
    rig, failures = started_rig()
    try:
        rig.master._listener.on_error(OSError("read failed"))  # what python-can's notifier calls as it dies
        assert failures == ["thread can-notifier died: OSError: read failed"]
    finally:
        rig.close()


@pytest.mark.slow
def test_drives_rebooting_again_and_again_during_a_walk_leave_the_master_whole(started_rig):
    """Ten reboots, one drive after another, while the legs turn: each halts the robot until the
    drive is reconfigured and enabled again (the worker replacing the link's unwrapper under the
    master's lock while TxPDOs arrive), no thread dies, and the legs turn again when commanded."""
    rig, failures = started_rig()
    try:
        rig.master.command(command(False, 0.0, 1.0))
        assert wait_for(lambda: all(abs(v - 1.0) < 0.05 for v in rig.model.velocities))
        expected = {leg: 0 for leg in range(1, 7)}
        for round_index in range(10):
            leg = 1 + (round_index * 5) % 6
            expected[leg] += 1
            rig.emulator.drive_of_leg(leg).reboot()
            link = rig.master.links[leg - 1]
            assert wait_for(lambda: link.reboots == expected[leg]), (leg, link.reboots)
            assert wait_for(lambda: link.configured and link.state is DriveState.OPERATION_ENABLED
                            and link.homing is Homing.REBOOTED and rig.master.halt_reason == "", 10.0), \
                (leg, link.state, rig.master.halt_reason)
        assert not failures
        assert [link.reboots for link in rig.master.links] == [expected[leg] for leg in range(1, 7)]
        assert rig.master._thread is not None and rig.master._thread.is_alive()
        rig.master.command(command(False, 0.0, 1.5))
        assert wait_for(lambda: all(abs(v - 1.5) < 0.05 for v in rig.model.velocities))
    finally:
        rig.close()


def test_stopping_the_master_waits_until_every_drive_reports_its_power_stage_off():
    rig = Rig()
    try:
        rig.master.start()
        rig.master.command(command(False, 0.0, 2.0))
        assert wait_for(lambda: all(abs(v - 2.0) < 0.05 for v in rig.model.velocities))
        rig.master.stop()
        assert all(link.state not in (DriveState.OPERATION_ENABLED, DriveState.QUICK_STOP_ACTIVE)
                   for link in rig.master.links), [link.state for link in rig.master.links]
        assert all(drive.machine.state is not DriveState.OPERATION_ENABLED for drive in rig.emulator.drives.values())
        assert not any("not reported disabled" in text for _, text in rig.events)
    finally:
        rig.master_network.disconnect()
        rig.drives.close()


def _bringup_of(tmp_path, entries: str):
    """`clhero_bringup <profile file>` as a person starts it (its own process, its children)."""
    from clhero_bringup.processes import executable_path

    profile = tmp_path / "one.yaml"
    profile.write_text("processes:\n" + entries)
    return subprocess.Popen([str(executable_path("clhero_bringup", "clhero_bringup")), str(profile),
                             "--log-dir", str(tmp_path / "logs")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _children(pid: int) -> list[int]:
    from pathlib import Path

    found = []
    for status in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = status.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(status.parent.name))
    return found


@pytest.mark.slow
def test_the_bring_up_names_a_stopped_child_and_stops_the_robot(tmp_path):
    import os
    import signal

    from clhero_bringup.profiles import STOPPED_TIMEOUT_S

    bringup = _bringup_of(tmp_path, "  - {name: command_interface, package: clhero_gait_controller, "
                                    "executable: command_interface}\n")
    try:
        assert wait_until(lambda: _children(bringup.pid), 20.0)
        [child] = _children(bringup.pid)
        time.sleep(2.0)  # up and spinning
        os.kill(child, signal.SIGSTOP)
        stopped_at = time.monotonic()
        _, stderr = bringup.communicate(timeout=STOPPED_TIMEOUT_S + 20.0)
        assert bringup.returncode == 1, stderr
        assert "command_interface is stopped (SIGSTOP or a debugger)" in stderr and "stopping the robot" in stderr
        assert time.monotonic() - stopped_at < STOPPED_TIMEOUT_S + 12.0  # noticed, then everything stopped
    finally:
        if bringup.poll() is None:
            bringup.kill()


def test_the_bring_up_says_why_a_child_ended_from_its_log(tmp_path):
    from types import SimpleNamespace

    from clhero_bringup.profiles import Bringup, load_profile

    (tmp_path / "one.yaml").write_text("processes:\n  - {name: sim_control_interface, package: clhero_sim_control, "
                                       "executable: sim_control_interface}\n")
    bringup = Bringup(load_profile(str(tmp_path / "one.yaml")), tmp_path)
    log = tmp_path / "sim_control_interface.log"
    log.write_text("[INFO] up\n[FATAL] [sim_control_interface]: thread mujoco died: FloatingPointError: unstable; "
                   "the process ends\nTraceback (most recent call last):\n")
    bringup.processes["sim_control_interface"] = SimpleNamespace(log_path=log)
    [spec] = bringup.profile.hosts()
    text = bringup.describe_death(spec, 1)
    assert text.startswith("sim_control_interface (clhero_sim_control sim_control_interface) ended with exit status 1")
    assert "thread mujoco died: FloatingPointError: unstable" in text and f"log: {log}" in text
    log.write_text("[INFO] up\n")  # nothing said: only how it ended
    assert "died" not in bringup.describe_death(spec, 1)


HANGING_NODE = '''
import time
from rclpy.node import Node
from clhero_core.ros.spinning import run_node_main

class Hangs(Node):
    def __init__(self):
        super().__init__("hangs")
        self.create_timer({hang_after_s}, self.hang_in_a_callback)

    def hang_in_a_callback(self):
        time.sleep(3600.0)

run_node_main(Hangs)
'''


def _node_process(tmp_path, name: str, hang_after_s: float):
    from clhero_bringup.processes import NodeProcess

    script = tmp_path / f"{name}.py"
    script.write_text(HANGING_NODE.format(hang_after_s=hang_after_s))
    return NodeProcess(name, [sys.executable, str(script)], tmp_path / f"{name}.log", heartbeat=True)


@pytest.mark.slow
def test_the_bring_up_names_a_child_whose_executor_hangs_and_stops_the_robot(tmp_path):
    """A real node process, alive and scheduled, whose executor is stuck in a callback: its
    heartbeat stops, the watch says so with the callback in its stacks exactly past
    UNANSWERING_TIMEOUT_S of silence and not at it, and asks the robot stopped; a healthy child
    beside it beats on and is not named."""
    from clhero_bringup.profiles import UNANSWERING_TIMEOUT_S, Bringup, ChildWatch, load_profile
    from clhero_core.executor_heartbeat import HEARTBEAT_PERIOD_S

    (tmp_path / "two.yaml").write_text(
        "processes:\n  - {name: command_interface, package: clhero_gait_controller, executable: command_interface}\n"
        "  - {name: legs_odometry, package: clhero_odom, executable: legs_odometry}\n")
    bringup = Bringup(load_profile(str(tmp_path / "two.yaml")), tmp_path)
    bringup.processes["command_interface"] = _node_process(tmp_path, "command_interface", hang_after_s=2.0)
    bringup.processes["legs_odometry"] = _node_process(tmp_path, "legs_odometry", hang_after_s=3600.0)
    watch = ChildWatch(bringup)
    try:
        hung, healthy = bringup.processes["command_interface"], bringup.processes["legs_odometry"]
        assert wait_until(lambda: hung.silent_for() is not None and healthy.silent_for() is not None, 20.0)
        assert watch.poll() == ([], False)  # both beating
        assert wait_until(lambda: hung.silent_for() > 3 * HEARTBEAT_PERIOD_S, 10.0)  # hung now
        last_beat = hung._heartbeat.last_beat_monotonic
        assert watch.poll(last_beat + UNANSWERING_TIMEOUT_S) == ([], False)  # at the limit: not yet
        assert healthy.silent_for() < 3 * HEARTBEAT_PERIOD_S
        time.sleep(0.3)
        reports, stop_the_robot = watch.poll(last_beat + UNANSWERING_TIMEOUT_S + 0.01)
        assert stop_the_robot
        [report] = reports  # the healthy one is not named
        assert report.startswith("command_interface is running but its executor has run nothing for ")
        assert "stopping the robot" in report and "hang_in_a_callback" in report  # its stacks, from its log
        assert watch.poll(last_beat + 2 * UNANSWERING_TIMEOUT_S) == ([], False)  # said once
    finally:
        bringup.stop(timeout=5.0)


def test_a_heartbeat_pipe_tells_since_when_its_writer_is_silent():
    import os

    from clhero_core.executor_heartbeat import HeartbeatPipe, beat

    pipe = HeartbeatPipe()
    try:
        assert pipe.silent_for(100.0) is None  # never beat: still starting
        beat(pipe.child_fd)
        assert pipe.silent_for(100.0) == 0.0
        assert pipe.silent_for(102.5) == 2.5  # nothing since
        for _ in range(100000):  # a full pipe is no failure of the writer
            beat(pipe.child_fd)
        assert pipe.silent_for(103.0) == 0.0
    finally:
        os.close(pipe.child_fd)
        pipe.close()
