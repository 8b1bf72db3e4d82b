"""control_terminal: drive the gait controller from a terminal with single keys (thesis 9.1).

    ros2 run clhero_gait_controller control_terminal [--gait-params best.yaml]

The menu is terminal_menu.TerminalMenu; this module gives it a raw terminal (keys without
Enter, no echo, Ctrl-C a key: it quits the menu and cancels a line; lines echoed as typed; the
terminal restored on exit and on errors), a GaitCommander for the orders (every call with a
timeout: the terminal never hangs on a service), the emergency stop's latched state, and a
cmd_vel publisher that repeats the drive mode's velocity at 10 Hz (the cmd_vel interface stops
the robot when it falls silent). The terminal is an operator (commander.operator_identity): the
robot stops a walk it ordered when its heartbeat falls silent (the link died, the terminal
hung), and the status line shows the link as the terminal sees it.
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import termios
import threading
from pathlib import Path
from typing import Optional

import rclpy
from geometry_msgs.msg import Twist
from std_msgs.msg import Bool

from clhero_core.gait_params import load_gait_params
from clhero_core.ros.qos import LATCHED_QOS, STREAM_QOS
from clhero_core.ros.spinning import SpinThread, init_for_executable, steady_clock
from clhero_core.ros.topics import EMERGENCY_STOP_ACTIVE

from .commander import GaitCommander, operator_identity
from .terminal_menu import TerminalMenu, key_from_sequence

#: How often the drive mode's velocity is repeated on cmd_vel [s].
CMD_VEL_PERIOD_S = 0.1
#: How often the status line is looked at while no key comes [s].
STATUS_REFRESH_S = 0.5
#: How long the rest of an escape sequence may take to arrive [s].
ESCAPE_SEQUENCE_WAIT_S = 0.05
#: Silence of the robot's operator_link (2 Hz) after which the status line says the link is lost [s].
LINK_LOST_AFTER_S = 1.5


class RawTerminal:
    """stdin without line buffering or echo while in use; the old settings restored on exit."""

    def __init__(self, stream=sys.stdin) -> None:
        self.fd = stream.fileno()
        self._saved = termios.tcgetattr(self.fd)

    def __enter__(self) -> "RawTerminal":
        self._raw()
        return self

    def __exit__(self, *exc_info) -> None:
        termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)

    def _raw(self) -> None:
        attributes = termios.tcgetattr(self.fd)
        # lflag: keys one by one, not echoed; Ctrl-C arrives as a key (the menu quits on it)
        attributes[3] &= ~(termios.ICANON | termios.ECHO | termios.ISIG)
        attributes[6][termios.VMIN], attributes[6][termios.VTIME] = 1, 0
        termios.tcsetattr(self.fd, termios.TCSADRAIN, attributes)

    def read_key(self) -> Optional[str]:
        """The next key, or None when none came within STATUS_REFRESH_S (the menu redraws its status)."""
        if not select.select([self.fd], [], [], STATUS_REFRESH_S)[0]:
            return None
        first = os.read(self.fd, 1).decode(errors="replace")
        if first != "\x1b":
            return first
        sequence = [first]
        while len(sequence) < 3 and select.select([self.fd], [], [], ESCAPE_SEQUENCE_WAIT_S)[0]:
            sequence.append(os.read(self.fd, 1).decode(errors="replace"))
        return key_from_sequence(sequence)

    def read_line(self, prompt: str) -> Optional[str]:
        """A line, echoed as typed (backspace edits); None on Ctrl-C, or Ctrl-D on an empty line.
        Read key by key in the raw mode: Ctrl-C never becomes a SIGINT (rclpy would shut down)."""
        self._echo(prompt)
        typed: list[str] = []
        while True:
            character = os.read(self.fd, 1).decode(errors="replace")
            if character in ("\r", "\n"):
                self._echo("\n")
                return "".join(typed)
            if character == "\x03" or (character == "\x04" and not typed):
                self._echo("^C\n" if character == "\x03" else "\n")
                return None
            if character in ("\x7f", "\b"):
                if typed:
                    typed.pop()
                    self._echo("\b \b")
            elif character == "\x1b":  # an arrow key's sequence: not part of a line
                while select.select([self.fd], [], [], ESCAPE_SEQUENCE_WAIT_S)[0]:
                    os.read(self.fd, 1)
            elif character.isprintable():
                typed.append(character)
                self._echo(character)

    @staticmethod
    def _echo(text: str) -> None:
        sys.stdout.write(text)
        sys.stdout.flush()


class TerminalNode:
    """The terminal's ROS side: the orders, the e-stop state and the cmd_vel repeater."""

    def __init__(self) -> None:
        self.commander = GaitCommander("control_terminal", operator_id=operator_identity("control_terminal"))
        self.node = rclpy.create_node("control_terminal_io", start_parameter_services=False)
        self._lock = threading.Lock()
        self._velocity: Optional[tuple[float, float]] = None
        self.emergency_stop: Optional[bool] = None
        self._cmd_vel = self.node.create_publisher(Twist, "cmd_vel", STREAM_QOS)
        self.node.create_subscription(Bool, EMERGENCY_STOP_ACTIVE, self._on_estop, LATCHED_QOS)
        self.node.create_timer(CMD_VEL_PERIOD_S, self._repeat_velocity, clock=steady_clock())
        self._spinner = SpinThread([self.node], name="control_terminal_io")

    def _on_estop(self, message: Bool) -> None:
        self.emergency_stop = bool(message.data)

    def publish_velocity(self, linear: float, angular: float) -> None:
        """Repeat this velocity on cmd_vel until the next call; zero is sent once, then nothing."""
        with self._lock:
            self._velocity = (linear, angular)
        self._repeat_velocity()

    def _repeat_velocity(self) -> None:
        with self._lock:
            velocity = self._velocity
            if velocity == (0.0, 0.0):
                self._velocity = None
        if velocity is None:
            return
        twist = Twist()
        twist.linear.x, twist.angular.z = velocity
        self._cmd_vel.publish(twist)

    def close(self) -> None:
        self._spinner.stop()
        self.node.destroy_node()
        self.commander.close()


def gait_file_args(arguments: list[str]) -> dict[str, str]:
    """control_terminal [--gait-params FILE] (ROS arguments removed): {pattern: args} of the gait
    file, sent by a start on Enter; exits with a usage error for a file that is not one."""
    parser = argparse.ArgumentParser(prog="control_terminal", description=__doc__.split("\n")[0])
    parser.add_argument("--gait-params", type=Path, metavar="FILE",
                        help="a gait file (gait_search's best.yaml): a start of its pattern sends its args on Enter")
    options = parser.parse_args(arguments)
    if options.gait_params is None:
        return {}
    try:
        params = load_gait_params(options.gait_params)
    except ValueError as error:
        parser.error(str(error))
    return {params.pattern: params.args_text()}


def main(args: Optional[list[str]] = None) -> None:
    arguments = list(sys.argv if args is None else args)
    gait_args = gait_file_args(rclpy.utilities.remove_ros_args(arguments)[1:])
    init_for_executable(arguments)
    if not sys.stdin.isatty():
        print("control_terminal needs a terminal (stdin is not one)", file=sys.stderr)
        sys.exit(2)
    ros = TerminalNode()

    def write(text: str) -> None:
        end = "" if text.endswith(": ") or text.endswith("] ") else "\n"
        sys.stdout.write(text + end)
        sys.stdout.flush()

    try:
        with RawTerminal() as terminal:
            menu = TerminalMenu(ros.commander, terminal.read_key, terminal.read_line, write, ros.publish_velocity,
                                lambda: ros.emergency_stop,
                                link=lambda: ros.commander.link().describe(LINK_LOST_AFTER_S), gait_args=gait_args)
            menu.run()
    except KeyboardInterrupt:
        write("\nbye (Ctrl-C)")
    finally:
        ros.publish_velocity(0.0, 0.0)
        ros.close()
        if rclpy.ok():
            rclpy.shutdown()
