"""clhero_vel_interface: walk at the velocity a navigation stack (or a pad, or a terminal) asks for.

| topic / service          | type                                  | what                                  |
|--------------------------|---------------------------------------|---------------------------------------|
| cmd_vel (in)             | geometry_msgs/Twist (or TwistStamped) | linear.x [m/s], angular.z [rad/s]     |
| gait_manager_status (in) | clhero_msgs/GaitManagerStatus         | which pattern is active               |
| gait_pattern_control     | (client)                              | start / update_args / the idle order  |

Each fresh command is turned into a gait (velocity_mapping: forward or backward walking, turning
in place, walking on an arc) at `control_rate_hz`: the pattern is started when it is not the
active one (or its direction changed), otherwise only args that changed are sent (update_args:
the gait takes them at its next phase, without stopping). Orders never wait in the control timer:
each goes out without waiting (GaitCommander.order_async) and the next decision is taken once it
is answered. A zero twist, or silence longer than
`cmd_vel_timeout_s`, starts `stand_up` once (the legs return to standing) and the interface stays
quiet until the next non-zero command, so it never fights another front end. Non-finite values
are dropped with a warning; speeds beyond reach are clamped, with one warning per episode.
"""

from __future__ import annotations

import math
import queue
from typing import Any, Optional

from geometry_msgs.msg import Twist, TwistStamped
from rclpy.node import Node

from clhero_core.robot_geometry import DEFAULT_LEG_SHAPE, LEG_SHAPES, MAX_LEG_VELOCITY
from clhero_core.ros.parameters import parameter_declarer
from clhero_core.ros.qos import STREAM_QOS
from clhero_core.ros.spinning import run_node_main
from clhero_gait_controller.commander import GaitCommander
from clhero_gait_controller.response_codes import Order

from .velocity_mapping import IDLE_PATTERN, GaitCalibration, GaitPlan, MappingSettings, plan

CMD_VEL = "cmd_vel"
#: Args whose change needs a restart of the walking pattern (the legs stand where the old sense put them).
RESTART_ARGS = ("direction",)
#: Relative change of an arg below which it is not re-sent (a navigation stack's jitter).
ARG_CHANGE_TOLERANCE = 0.02


def args_changed(old: dict[str, Any], new: dict[str, Any]) -> bool:
    for name, value in new.items():
        before = old.get(name)
        if isinstance(value, float) and isinstance(before, float):
            if abs(value - before) > ARG_CHANGE_TOLERANCE * max(abs(value), abs(before), 1e-3):
                return True
        elif value != before:
            return True
    return False


class VelInterfaceNode(Node):
    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("clhero_vel_interface", **node_kwargs)
        declare = parameter_declarer(self)
        stamped = declare("stamped", False, "Subscribe geometry_msgs/TwistStamped instead of Twist")
        self.timeout_s = declare("cmd_vel_timeout_s", 0.5, "Silence on cmd_vel that stops the walk [s]", 0.05, 10.0)
        rate = declare("control_rate_hz", 10.0, "How often commands are turned into orders [Hz]", 1.0, 100.0)
        shape = declare("leg_shape", DEFAULT_LEG_SHAPE, f"C-leg: {' | '.join(sorted(LEG_SHAPES))}")
        if shape not in LEG_SHAPES:
            raise ValueError(f"unknown leg_shape {shape!r}")
        defaults, mapping = GaitCalibration(), MappingSettings()  # the one place of the defaults
        calibration = GaitCalibration(
            step_efficiency=declare("step_efficiency", defaults.step_efficiency,
                                    "Walked / geometric half-step at speed (plus slow_step_rad_per_s / w)", 0.1, 2.0),
            slow_step_rad_per_s=declare("slow_step_rad_per_s", defaults.slow_step_rad_per_s,
                                        "How much further slow steps walk: efficiency + this / w [rad/s]", 0.0, 2.0),
            max_step_efficiency=declare("max_step_efficiency", defaults.max_step_efficiency,
                                        "The slowest steps' walked / geometric half-step", 0.1, 3.0),
            effective_track_m=declare("effective_track_m", defaults.effective_track_m,
                                      "Turning in place: 2 v_side / yaw rate [m]", 0.05, 5.0),
            effective_arc_track_m=declare("effective_arc_track_m", defaults.effective_arc_track_m,
                                          "On an arc: 2 v s / yaw rate [m]", 0.05, 5.0),
            arc_speed_loss=declare("arc_speed_loss", defaults.arc_speed_loss,
                                   "On an arc the speed is (1 - loss s^2) of straight", 0.0, 1.0))
        self.settings = MappingSettings(
            shape=LEG_SHAPES[shape], calibration=calibration,
            ground_angle=declare("ground_angle", mapping.ground_angle, "Sweep the gait starts from [rad]", 0.1, 3.6),
            max_ground_angle=declare("max_ground_angle", mapping.max_ground_angle, "Widest sweep [rad]", 0.1, 3.6),
            max_air_velocity=declare("max_air_velocity", mapping.max_air_velocity, "Fastest aerial leg speed [rad/s]",
                                     0.1, MAX_LEG_VELOCITY),
            max_ground_velocity=declare("max_ground_velocity", mapping.max_ground_velocity, "Fastest ground leg "
                                        "speed (the calibrated range) [rad/s]", 0.1, MAX_LEG_VELOCITY),
            min_linear_speed=declare("min_linear_speed", mapping.min_linear_speed, "Slower is zero [m/s]", 0.0, 1.0),
            min_angular_speed=declare("min_angular_speed", mapping.min_angular_speed, "Slower is zero [rad/s]",
                                      0.0, 1.0))
        self.commander = GaitCommander(f"{self.get_name()}_orders", namespace=self.get_namespace(),
                                       context=self.context)
        self._latest: Optional[tuple[float, float, float]] = None  # (linear, angular, arrival on the node clock)
        self._sent: Optional[GaitPlan] = None  # what the interface last ordered; None = quiet
        self._in_flight: Optional[GaitPlan] = None  # the plan of the order out, not answered yet
        self._answers: queue.SimpleQueue = queue.SimpleQueue()  # (plan, order, why, OrderResult), from the commander
        self._warned = False
        self.dropped = 0
        message_type = TwistStamped if stamped else Twist
        self.create_subscription(message_type, CMD_VEL, self._on_twist, STREAM_QOS)
        self.create_timer(1.0 / rate, self._control)  # node clock: the timeout is of sim time in simulation
        self.get_logger().info(f"cmd_vel ({message_type.__name__}) -> gaits; stop after {self.timeout_s:g} s of "
                               "silence")

    def _on_twist(self, message: Any) -> None:
        twist = message.twist if isinstance(message, TwistStamped) else message
        linear, angular = twist.linear.x, twist.angular.z
        if not (math.isfinite(linear) and math.isfinite(angular)):
            self.dropped += 1
            self.get_logger().warning(f"cmd_vel with a non-finite value dropped (linear.x {linear}, angular.z "
                                      f"{angular})", throttle_duration_sec=5.0)
            return
        self._latest = (linear, angular, self._now())

    def _control(self) -> None:
        self._take_answers()
        if self._in_flight is not None:
            return  # the next decision once the order out is answered (within its timeout)
        latest = self._latest
        fresh = latest is not None and self._now() - latest[2] <= self.timeout_s
        wanted = plan(self.settings, latest[0], latest[1]) if fresh else GaitPlan(IDLE_PATTERN, {})
        if wanted.pattern == IDLE_PATTERN:
            if self._sent is not None and self._sent.pattern != IDLE_PATTERN:
                why = "a zero cmd_vel" if fresh else f"no cmd_vel for {self.timeout_s:g} s"
                self._order_start(wanted, f"{why}: standing")
            self._warned = False
            return
        if wanted.clamped and not self._warned:
            self.get_logger().warning(wanted.clamped)
            self._warned = True
        status = self.commander.status()
        active = status.active_pattern if status is not None else ""
        sent = self._sent
        if sent is None or sent.pattern != wanted.pattern or active != wanted.pattern or \
                any(sent.args.get(name) != wanted.args.get(name) for name in RESTART_ARGS):
            self._order_start(wanted, f"walking at {wanted.expected_speed:+.3f} m/s, {wanted.expected_yaw_rate:+.3f}"
                                      " rad/s")
        elif args_changed(sent.args, wanted.args):
            self._send(wanted, Order.UPDATE_ARGS, "")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _order_start(self, wanted: GaitPlan, why: str) -> None:
        self._send(wanted, Order.START, why)

    def _send(self, wanted: GaitPlan, order: str, why: str) -> None:
        self._in_flight = wanted
        self.commander.order_async(wanted.pattern, order, wanted.args_text(),
                                   lambda result: self._answers.put((wanted, order, why, result)))

    def _take_answers(self) -> None:
        """The answers that came (on the commander's thread) since the last control tick."""
        while True:
            try:
                wanted, order, why, result = self._answers.get_nowait()
            except queue.Empty:
                return
            self._in_flight = None
            if result.ok:
                self._sent = wanted
                if why:
                    self.get_logger().info(f"{why} ({wanted.pattern} {wanted.args_text()})".replace(" ()", ""))
            else:
                self.get_logger().warning(f"{order} {wanted.pattern} refused ({result.code}): {result.message}",
                                          throttle_duration_sec=2.0)

    def destroy_node(self) -> None:
        self.commander.close()
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(VelInterfaceNode, args)


def limits_main(args: Optional[list[str]] = None) -> None:
    """vel_limits: print the reachable speeds of each leg shape (the default calibration)."""
    from .velocity_mapping import limits_table

    print(limits_table(MappingSettings()))
