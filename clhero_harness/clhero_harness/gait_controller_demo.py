"""gait_controller_demo: the gait controller end to end, in one process.

Starts the gait pattern interface, the command interface, ideal kinematic legs and the
check_mode pattern (each a separate node, one executor), then drives a scripted sequence of
orders and prints the registry, every answer, the FSM states and the leg angles.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Optional

import rclpy

from clhero_core.ros.qos import STATE_QOS
from clhero_core.ros.spinning import SpinThread
from clhero_core.ros.topics import LEGS_STATE
from clhero_gait_controller.command_interface import CommandInterfaceNode
from clhero_gait_controller.commander import GaitCommander, OrderResult
from clhero_gait_controller.gait_pattern_interface import GaitPatternInterfaceNode
from clhero_gait_controller.patterns import check_mode
from clhero_msgs.msg import LegState
from clhero_sim_control.ideal_actuator_interface import IdealActuatorInterfaceNode


class LegWatcher:
    """Keeps the latest legs_state for printing."""

    def __init__(self, node: rclpy.node.Node) -> None:
        self.latest: Optional[LegState] = None
        node.create_subscription(LegState, LEGS_STATE, self._on_state, STATE_QOS)

    def _on_state(self, message: LegState) -> None:
        self.latest = message

    def describe(self) -> str:
        if self.latest is None:
            return "no leg state yet"
        angles = " ".join(f"{math.degrees(p):6.1f}" for p in self.latest.pos)
        speeds = " ".join(f"{v:+5.2f}" for v in self.latest.vel)
        return f"legs [deg] {angles} | [rad/s] {speeds}"


def main(args: Optional[list[str]] = None) -> None:
    started = time.monotonic()
    arguments = list(sys.argv if args is None else args)
    if "--ros-args" not in arguments:  # keep the report readable: node logs at WARN and above
        arguments += ["--ros-args", "--log-level", "warn"]
    rclpy.init(args=arguments)
    robot = check_mode.build()
    manager = GaitPatternInterfaceNode()
    chain = [CommandInterfaceNode(), IdealActuatorInterfaceNode(), robot.node]
    nodes = [manager, *chain]
    watcher = LegWatcher(chain[1])
    robot.start()
    # The gait pattern interface waits for the command interface inside its service callback:
    # it gets an executor (thread) of its own.
    spinners = [SpinThread(group) for group in ([manager], chain)]
    commander = GaitCommander("demo_commander")

    def show(label: str, result: OrderResult) -> None:
        print(f"  {label:<44} -> ans {result.code:>2}  {result.message}")

    def wait_state(state: int, timeout: float = 10.0) -> None:
        status = commander.wait_for_status(lambda s: s.active_state == state, timeout)
        where = f"state {state} reached" if status else f"state {state} NOT reached within {timeout:g} s"
        print(f"    ... {where}; {watcher.describe()}")

    try:
        if not commander.wait_for_patterns([check_mode.PATTERN_NAME], timeout=30.0):
            raise SystemExit("check_mode did not register within 30 s")
        status = commander.status()
        print("Registered gait patterns:")
        for info in status.patterns:
            declared = ", ".join(f"{a.name} ({a.type}, default {float(a.default_value):.4g} {a.unit}, "
                                 f"range [{a.min_value:g}, {a.max_value:g}])" for a in info.args)
            print(f"  {info.pattern_name:<12} node {info.node_name}, states {list(info.state_ids)}, args: {declared}")
        print("Scripted orders:")
        show("start check_mode", commander.start("check_mode"))
        wait_state(2)
        show("pause check_mode", commander.pause("check_mode"))
        time.sleep(0.5)
        print(f"    ... paused: {watcher.describe()}")
        show("continue check_mode", commander.resume("check_mode"))
        wait_state(1)
        show("update_args check_mode 'velocity: 6.0'", commander.update_args("check_mode", "velocity: 6.0"))
        wait_state(2)
        time.sleep(0.2)
        print(f"    ... state 2 at the new velocity: {watcher.describe()}")
        show("force_state check_mode 1 (debug order)", commander.force_state("check_mode", 1))
        wait_state(1)
        show("force_state check_mode 7 (refused: no state 7)", commander.force_state("check_mode", 7))
        show("update_args check_mode 'velocity: 100' (refused)", commander.update_args("check_mode", "velocity: 100"))
        show("pause stand_up (refused: not registered)", commander.pause("stand_up"))
        show("dance check_mode (refused: unknown order)", commander.order("check_mode", "dance"))
        show("stop check_mode", commander.stop("check_mode"))
        time.sleep(0.3)
        print(f"    ... stopped: {watcher.describe()}")
        final = commander.status()
        print(f"Final status: active pattern {final.active_pattern or 'none'}; last event: {final.last_event}")
        print(f"Done in {time.monotonic() - started:.1f} s.")
    finally:
        commander.close()
        for spinner in spinners:
            spinner.stop()
        robot.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
