"""Helpers to run the gait controller chain in-process with real nodes and executors."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import rclpy

from clhero_core.leg_commands import LegCommandSet
from clhero_core.ros.messages import command_request
from clhero_core.ros.qos import COMMAND_QOS, STATE_QOS
from clhero_core.ros.spinning import SpinThread
from clhero_core.ros.topics import LEGS_COMMAND, LEGS_STATE
from clhero_gait_controller.clhero_robot import ClheroRobot
from clhero_gait_controller.command_interface import CommandInterfaceNode
from clhero_gait_controller.commander import GaitCommander
from clhero_gait_controller.gait_pattern_interface import GaitPatternInterfaceNode
from clhero_gait_controller.clhero_robot import run_patterns
from clhero_msgs.msg import LegCommand, LegState
from clhero_msgs.srv import LegCommandRequest
from clhero_sim_control.ideal_actuator_interface import IdealActuatorInterfaceNode


def leg_request(pattern_name: str, **fields) -> LegCommandRequest.Request:
    """A six-leg leg_command_request commanding every leg (zeros where fields give nothing)."""
    return command_request(LegCommandSet(**{"new_command": [True] * 6, **fields}), pattern_name)


def wait_until(predicate: Callable[[], bool], timeout: float, period: float = 0.01) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period)
    return predicate()


@dataclass
class Recorder:
    """Records legs_command and legs_state."""

    commands: list[tuple[float, LegCommand]] = field(default_factory=list)
    states: list[LegState] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def attach(self, node: rclpy.node.Node) -> None:
        node.create_subscription(LegCommand, LEGS_COMMAND, self._on_command, COMMAND_QOS)
        node.create_subscription(LegState, LEGS_STATE, self._on_state, STATE_QOS)

    def _on_command(self, message: LegCommand) -> None:
        with self.lock:
            self.commands.append((time.monotonic(), message))

    def _on_state(self, message: LegState) -> None:
        with self.lock:
            self.states.append(message)

    def last_state(self) -> Optional[LegState]:
        with self.lock:
            return self.states[-1] if self.states else None

    def commands_since(self, t0: float) -> list[LegCommand]:
        with self.lock:
            return [message for stamp, message in self.commands if stamp >= t0]


Spinner = SpinThread


class PatternRunner:
    """Runs ClheroRobots in a thread of their own (run_patterns)."""

    def __init__(self, robots: list[ClheroRobot]) -> None:
        self.robots = robots
        self.running = threading.Event()
        self.running.set()
        self.thread = threading.Thread(target=run_patterns, args=(robots, self.running.is_set), daemon=True)
        self.thread.start()

    def stop(self) -> None:
        self.running.clear()
        self.thread.join(timeout=3.0)
        for robot in self.robots:
            robot.node.destroy_node()


class Chain:
    """Gait pattern interface + command interface + ideal legs + a recorder + a commander."""

    def __init__(self, context, with_manager: bool = True, parameter_overrides: Optional[dict] = None,
                 actuator_overrides: Optional[dict] = None) -> None:
        self.context = context

        def parameters(values: Optional[dict]) -> list:
            return [rclpy.parameter.Parameter(k, value=v) for k, v in (values or {}).items()]

        self.command_interface = CommandInterfaceNode(context=context,
                                                      parameter_overrides=parameters(parameter_overrides))
        self.actuator = IdealActuatorInterfaceNode(context=context, parameter_overrides=parameters(actuator_overrides))
        self.recorder = Recorder()
        self.recorder.attach(self.actuator)
        self.chain_spinner = Spinner([self.command_interface, self.actuator])
        self.manager: Optional[GaitPatternInterfaceNode] = None
        self.manager_spinner: Optional[Spinner] = None
        if with_manager:
            self.start_manager()
        self.commander = GaitCommander("test_commander", context=context)
        self.runners: list[PatternRunner] = []

    def start_manager(self) -> None:
        self.manager = GaitPatternInterfaceNode(context=self.context)
        self.manager_spinner = Spinner([self.manager])

    def add_patterns(self, *robots: ClheroRobot) -> PatternRunner:
        runner = PatternRunner(list(robots))
        self.runners.append(runner)
        return runner

    def close(self) -> None:
        self.commander.close()
        for runner in self.runners:
            runner.stop()
        for spinner in (self.manager_spinner, self.chain_spinner):
            if spinner is not None:
                spinner.stop()
        for node in (self.manager, self.command_interface, self.actuator):
            if node is not None:
                node.destroy_node()
