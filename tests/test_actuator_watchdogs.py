"""The actuator interfaces' command intake and watchdog, node by node (real nodes, in-process, real DDS).

A legs_command whose arrays do not hold six values is dropped.

One velocity command, then silence: every leg stops within command_timeout_s (+ one control
period) and stays stopped; a steady 20 Hz stream never trips it; a paused simulation does not
trip it; after a timeout a new command moves the legs again. The exact timing on sim time is
proved on the simulation core (test_sim_core).
"""

from __future__ import annotations

import threading
import time

import rclpy
from chain_helpers import Spinner, wait_until
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool

from clhero_core.leg_commands import LegCommandSet
from clhero_core.ros.messages import command_message
from clhero_core.ros.qos import COMMAND_QOS, STATE_QOS
from clhero_core.ros.services import call_blocking
from clhero_core.ros.spinning import actuator_clock
from clhero_core.ros.topics import LEGS_COMMAND, LEGS_STATE
from clhero_msgs.msg import LegCommand, LegState, SimulationStatus
from clhero_msgs.srv import SetRobotPose
from clhero_sim_control.ideal_actuator_interface import IdealActuatorInterfaceNode
from clhero_sim_control.sim_control_interface import SimControlInterfaceNode

SPIN = LegCommandSet(vel=[2.0] * 6)


class Driver:
    """Publishes legs_command (once, or as a 20 Hz stream) and records legs_state and the status."""

    def __init__(self, context) -> None:
        self.node = rclpy.create_node("watchdog_driver", context=context)
        self.publisher = self.node.create_publisher(LegCommand, LEGS_COMMAND, COMMAND_QOS)
        self.states: list[LegState] = []
        self.statuses: list[SimulationStatus] = []
        self.last_sent = 0.0  # monotonic time of the last command published
        self.node.create_subscription(LegState, LEGS_STATE, self.states.append, STATE_QOS)
        self.node.create_subscription(SimulationStatus, "/sim_control_interface/status", self.statuses.append, 50)
        self._streaming = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def status(self) -> SimulationStatus:
        return self.statuses[-1]

    def send(self, command: LegCommandSet = SPIN) -> None:
        self.publisher.publish(command_message(command, "", self.node.get_clock().now().to_msg()))
        self.last_sent = time.monotonic()

    def stream(self, rate_hz: float = 20.0) -> None:
        self._streaming.set()

        def run() -> None:
            while self._streaming.is_set():
                self.send()
                time.sleep(1.0 / rate_hz)

        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()

    def silence(self) -> float:
        """Stop the stream; the time of the last command sent."""
        self._streaming.clear()
        if self._thread is not None:
            self._thread.join()
        return self.last_sent

    def velocities(self) -> list[float]:
        return list(self.states[-1].vel) if self.states else []

    def turning(self) -> bool:
        return bool(self.states) and all(v > 1.5 for v in self.velocities())

    def stopped(self) -> bool:
        return bool(self.states) and all(abs(v) < 0.05 for v in self.velocities())


def send_malformed(driver: Driver) -> None:
    """legs_command messages whose arrays do not hold six values, then time for them to act (but
    not for a command watchdog to halt legs they had set turning)."""
    for size in (0, 5, 7):
        message = command_message(SPIN, "", driver.node.get_clock().now().to_msg())
        message.vel = [2.0] * size
        driver.publisher.publish(message)
    time.sleep(0.15)


def test_ideal_legs_halt_on_silence_and_obey_the_next_command(ros_context):
    actuator = IdealActuatorInterfaceNode(context=ros_context,
                                          parameter_overrides=[Parameter("command_timeout_s", value=0.25)])
    driver = Driver(ros_context)
    spinner = Spinner([actuator, driver.node])
    try:
        assert wait_until(lambda: driver.publisher.get_subscription_count() > 0 and driver.states, 5.0)
        send_malformed(driver)
        assert driver.stopped() and actuator.command_timeouts == 0  # dropped, not executed
        driver.stream()
        assert wait_until(driver.turning, 5.0)
        time.sleep(0.75)  # a steady 20 Hz stream never trips it (three timeouts' worth)
        assert driver.turning() and actuator.command_timeouts == 0
        silent_from = driver.silence()
        assert wait_until(driver.stopped, 2.0)
        stopped_after = time.monotonic() - silent_from
        # 0.25 s after the last command arrived, at the legs' next 5 ms tick (+ scheduling on a busy machine)
        assert 0.25 - 0.005 < stopped_after < 0.25 + 0.3, stopped_after
        time.sleep(0.5)
        assert driver.stopped() and actuator.command_timeouts == 1  # stays stopped, tripped once
        driver.send()  # the next command is obeyed as usual
        assert wait_until(driver.turning, 2.0)
    finally:
        driver.silence()
        spinner.stop()
        actuator.destroy_node()
        driver.node.destroy_node()


def test_the_simulation_halts_on_silence_of_its_own_clock_and_not_while_paused(ros_context):
    simulation = SimControlInterfaceNode(context=ros_context, parameter_overrides=[
        Parameter("initial_pose", value="standing"), Parameter("command_timeout_s", value=0.25),
        Parameter("status_rate_hz", value=50.0)])
    driver = Driver(ros_context)
    pause = driver.node.create_client(SetBool, "/sim_control_interface/pause")
    set_pose = driver.node.create_client(SetRobotPose, "/sim_control_interface/set_pose")
    spinner = Spinner([simulation, driver.node])
    try:
        assert pause.wait_for_service(timeout_sec=5.0) and set_pose.wait_for_service(timeout_sec=5.0)
        # high above the floor, falling for the whole test: the legs turn freely
        assert call_blocking(set_pose, SetRobotPose.Request(z=50.0), 5.0).ans == SetRobotPose.Response.SUCCESS
        assert wait_until(lambda: driver.publisher.get_subscription_count() > 0 and driver.states, 5.0)
        send_malformed(driver)
        assert driver.stopped() and driver.status.commands_applied == 0  # dropped, not executed
        driver.stream()
        assert wait_until(driver.turning, 5.0)
        time.sleep(0.5)
        assert driver.turning() and driver.status.command_timeouts == 0
        assert call_blocking(pause, SetBool.Request(data=True), 5.0).success
        assert wait_until(lambda: driver.status.paused, 2.0)
        driver.silence()
        driver.send()  # one command arrives while paused: taken at the paused sim time when it resumes
        paused_sim_time = driver.status.sim_time
        time.sleep(1.0)  # 1 s of wall time without commands, but no sim time passes: no trip
        assert driver.status.paused and driver.status.sim_time == paused_sim_time
        assert driver.status.command_timeouts == 0
        assert call_blocking(pause, SetBool.Request(data=False), 5.0).success
        assert wait_until(lambda: driver.status.command_timeouts == 1, 5.0)
        assert wait_until(driver.stopped, 2.0)
        # The command sent while paused, taken as the simulation resumed, restarted the timeout at the
        # paused sim time: the first status showing the timeout is 0.25 s of sim time or more after
        # it (later by up to a status period, more when the test process starves the node's timer).
        reported_at = next(status.sim_time for status in list(driver.statuses) if status.command_timeouts == 1)
        assert 0.25 <= reported_at - paused_sim_time < 0.25 + 0.3, reported_at - paused_sim_time
        halted_at = driver.status.sim_time
        assert wait_until(lambda: driver.status.sim_time > halted_at + 0.5, 5.0)
        assert driver.stopped() and driver.status.command_timeouts == 1  # stays stopped
        driver.send()  # the same command as before the timeout: obeyed
        assert wait_until(driver.turning, 3.0)
    finally:
        driver.silence()
        spinner.stop()
        simulation.destroy_node()
        driver.node.destroy_node()


def test_the_keep_alive_ticks_on_the_clock_the_actuator_judges_silence_by(ros_context):
    from rclpy.clock import ClockType

    from clhero_gait_controller.command_interface import CommandInterfaceNode

    for use_sim_time, clock_type in ((True, ClockType.ROS_TIME), (False, ClockType.STEADY_TIME)):
        node = CommandInterfaceNode(context=ros_context, parameter_overrides=[
            Parameter("use_sim_time", value=use_sim_time), Parameter("command_resend_rate_hz", value=20.0)])
        try:
            resend = [timer for timer in node.timers if abs(timer.timer_period_ns - 50_000_000) < 1000]
            assert len(resend) == 1 and resend[0].clock.clock_type == clock_type
            assert actuator_clock(node).clock_type == clock_type
        finally:
            node.destroy_node()


def test_in_lockstep_the_barrier_not_the_heartbeat_watches_a_pattern_of_its_pattern_processes(ros_context):
    """In lockstep no tick completes without the active pattern's process, and the barrier drops it
    (halting the legs) when it falls silent: a heartbeat late on wall time (a stalled machine) must
    not halt the legs at whatever tick that happened to be. A pattern outside the barrier, and one
    whose process left it, are watched on their heartbeats as ever."""
    from clhero_gait_controller.command_interface import CommandInterfaceNode
    from clhero_msgs.msg import LockstepAck
    from clhero_msgs.srv import ChangeGaitPattern

    timeout_s = 0.1
    node = CommandInterfaceNode(context=ros_context, parameter_overrides=[
        Parameter("lockstep", value=True), Parameter("pattern_timeout_s", value=timeout_s)])

    def acknowledge(patterns: list[str], leaving: bool = False) -> None:
        node._on_lockstep_ack(LockstepAck(participant="gait_patterns", pattern_process=True, patterns=patterns,
                                          states_published=[1] * len(patterns), leaving=leaving))

    def halted_after_silence(active: str) -> bool:
        node._on_change_gait_pattern(ChangeGaitPattern.Request(name=active), ChangeGaitPattern.Response())
        time.sleep(1.5 * timeout_s)  # no heartbeat for longer than the timeout
        node._check_silence()
        return node._gate.silence_halted

    try:
        acknowledge(["walk", "turn"])
        assert not halted_after_silence("walk")
        assert not halted_after_silence("turn")
        assert halted_after_silence("outsider")
        acknowledge([], leaving=True)
        assert halted_after_silence("walk")
    finally:
        node.destroy_node()
