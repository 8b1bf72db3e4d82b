"""belt_drive: the bench's belt motor through a Firmata board (thesis 11.1.3, Fig. 11.12).

| topic / service            | type                   | what                                          |
| belt/set_point (in)        | clhero_msgs/BeltSpeed  | the belt's speed [m/s] (bench_control)        |
| belt/state (out)           | clhero_msgs/BeltSpeed  | the ramped speed written, its duty, stale     |
| /diagnostics (out)         | DiagnosticArray        | the board, the set-point's freshness          |

At `rate_hz` the newest set-point (or 0 when it is silent for `set_point_timeout_s`) is ramped at
`max_acceleration`, turned into a PWM duty by the calibration table and written. A board that
cannot be opened ends the node at start with the reason; one that stops answering or vanishes
ends it with status 1 (the bring-up stops the robot; the Arduino keeps its last duty, so the
driver's own stop is the lab's, docs/test-bench.md "Wiring"). At shutdown the duty goes to 0.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Header

from clhero_core.ros.messages import time_message
from clhero_core.ros.parameters import LiveParameter, parameter_declarer
from clhero_core.ros.spinning import NodeGroup, process_failure, run_node_groups, steady_clock
from clhero_core.ros.topics import BELT_SET_POINT, BELT_STATE, DIAGNOSTICS
from clhero_msgs.msg import BeltSpeed

from .belt import MAX_BELT_ACCELERATION, BeltDrive, DutyCalibration
from .firmata_board import BoardError, FirmataBelt

#: The calibration the drive starts with where none is measured yet: linear over the driver's
#: range up to the bench's 2 m/s (docs/test-bench.md "Calibrating the belt" replaces it).
NOMINAL_SPEEDS = [0.0, 2.0]
NOMINAL_DUTIES = [0.001, 1.0]


class BeltDriveNode(Node):
    def __init__(self, **node_arguments) -> None:
        super().__init__("belt_drive", **node_arguments)
        declare = parameter_declarer(self)
        port = declare("port", "/dev/ttyACM0", "The Arduino's serial port (StandardFirmata on it)")
        pin = declare("pwm_pin", 9, "The PWM pin wired to the XY-14AS driver's speed input", 2, 13)
        reset_wait_s = declare("board_reset_wait_s", 5.0, "Wait after opening the port for the Arduino's "
                                                          "auto-reset [s]", 0.0, 30.0)
        answer_timeout_s = declare("answer_timeout_s", 1.0, "A Firmata query unanswered this long: the board "
                                                            "is gone [s]", 0.05, 10.0)
        self.query_period_s = declare("query_period_s", 0.5, "How often the board is asked its firmware (its "
                                                             "liveness) [s]", 0.05, 10.0)
        speeds = declare("calibration_speeds", NOMINAL_SPEEDS, "Calibrated belt speeds [m/s], increasing")
        duties = declare("calibration_duties", NOMINAL_DUTIES, "The PWM duty [0..1] of each calibrated speed")
        rate_hz = declare("rate_hz", 50.0, "How often the duty is written [Hz]", 1.0, 500.0)
        calibration = DutyCalibration.from_lists(speeds, duties)
        acceleration = declare("max_acceleration", MAX_BELT_ACCELERATION,
                               "The belt's largest acceleration and deceleration [m/s^2] (thesis 11.1.3)", 0.01,
                               MAX_BELT_ACCELERATION, live=LiveParameter(lambda value: self.drive.ramp.set_acceleration(value)))
        timeout_s = declare("set_point_timeout_s", 0.5, "A set-point silent this long stops the belt [s]", 0.01, 10.0,
                            live=LiveParameter(lambda value: self.drive.watchdog.set_timeout(value)))
        self.drive = BeltDrive(calibration, acceleration, timeout_s)
        self.clock = steady_clock()
        self.board = FirmataBelt(port, pin, reset_wait_s, answer_timeout_s)
        self.get_logger().info(f"belt drive: {self.board.firmware} on {port}, PWM pin {pin}; calibrated up to "
                               f"{calibration.max_speed:.2f} m/s")
        self._fail = process_failure(self, halt=self.stop_belt)
        self._note = ""
        self._last = None
        self._state = self.create_publisher(BeltSpeed, BELT_STATE, 10)
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_subscription(BeltSpeed, BELT_SET_POINT, self._on_set_point, 10)
        self.create_timer(1.0 / rate_hz, self._on_timer, clock=self.clock)
        self.create_timer(1.0, self._publish_diagnostics, clock=self.clock)

    def _now(self) -> float:
        return self.clock.now().nanoseconds * 1e-9

    def _on_set_point(self, message: BeltSpeed) -> None:
        note = self.drive.set_point(message.speed, self._now())
        if note and note != self._note:
            self.get_logger().warning(f"belt set-point {note}")
        self._note = note

    def _on_timer(self) -> None:
        step = self.drive.step(self._now())
        try:
            self.board.write_duty(step.duty)
            self.board.check_alive(self.query_period_s)
        except BoardError as error:
            self._fail("belt-drive", error)  # its line: "thread belt-drive died: BoardError: ..."
            return
        self._last = step
        self._state.publish(BeltSpeed(header=self._header(), speed=step.speed, duty=step.duty, stale=step.silent,
                                      travel=step.travel))

    def _header(self) -> Header:
        return Header(stamp=time_message(self._now()), frame_id="bench")

    def _publish_diagnostics(self) -> None:
        step = self._last
        level = DiagnosticStatus.OK if step is not None and not step.silent else DiagnosticStatus.WARN
        message = "running" if level == DiagnosticStatus.OK else "set-point silent: belt stopped or stopping"
        values = [KeyValue(key="firmware", value=self.board.firmware), KeyValue(key="port", value=self.board.port)]
        if step is not None:
            values += [KeyValue(key="speed", value=f"{step.speed:.3f}"), KeyValue(key="duty", value=f"{step.duty:.4f}")]
        self._diagnostics.publish(DiagnosticArray(header=self._header(), status=[DiagnosticStatus(
            level=level, name="belt_drive", message=message, hardware_id=self.board.port, values=values)]))

    def stop_belt(self) -> None:
        """Duty 0 and the port closed (shutdown, or the halt of a failure)."""
        try:
            self.board.close()
        except BoardError as error:
            self.get_logger().error(f"stopping the belt: {error}")


def build(groups: list[NodeGroup], **node_arguments) -> None:
    node = BeltDriveNode(**node_arguments)
    groups.append(NodeGroup([node], stop=node.stop_belt))


def main(args=None) -> None:
    try:
        run_node_groups(build, args)
    except BoardError as error:
        raise SystemExit(f"belt_drive: {error}") from error
