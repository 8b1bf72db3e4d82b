"""Command Interface node: the one gate between the gait patterns and the actuator interface.

Serves `change_gait_pattern` (from the gait pattern interface) and `leg_command_request` (from
the patterns), publishes `legs_command` on every accepted request and re-sends it at
`command_resend_rate_hz` (a keep-alive for the actuator's command watchdog, on the clock that
watchdog uses: sim time in simulation, the steady clock otherwise), relays
`legs_state` to the patterns as `legs_state_com` (at most
`state_relay_rate_hz` on the states' own stamps, or the node clock for unstamped states, so that
it scales with sim time whatever the /clock rate; dropped states are never deserialised and
relayed ones are forwarded as received bytes), and halts every
leg when the pattern changes, on `emergency_stop` and when the active pattern is silent for
`pattern_timeout_s` (steady clock, so paused sim time cannot disable it).

Single-threaded by design: one executor thread runs every callback, so the command table needs no
lock. Emergency stop: service `emergency_stop` (std_srvs/SetBool, true = engage, false = release);
its state is latched on `emergency_stop_active` (std_msgs/Bool).
"""

from __future__ import annotations

from typing import Optional

from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from clhero_core.leg_commands import CommandLimits, LegCommandSet
from clhero_core.ros.messages import command_message, has_six_legs, header_stamp_ns
from clhero_core.ros.parameters import declare_parameter
from clhero_core.ros.qos import COMMAND_QOS, LATCHED_QOS, ORDER_QOS, RELAY_INPUT_QOS, STATE_QOS
from clhero_core.ros.spinning import actuator_clock, run_node_main, steady_clock
from clhero_core.ros.topics import (CHANGE_GAIT_PATTERN, EMERGENCY_STOP, EMERGENCY_STOP_ACTIVE, LEGS_COMMAND,
    LEGS_STATE, LEGS_STATE_COM, LEG_COMMAND_REQUEST, PATTERN_STATE)
from clhero_msgs.msg import LegCommand, LegState, PatternState
from clhero_msgs.srv import ChangeGaitPattern, LegCommandRequest

from .command_gate import CommandGate, Published, RelayRateLimiter
from .gait_manager import PATTERN_NAME_PATTERN
from .response_codes import ChangeAnswer


class CommandInterfaceNode(Node):
    """Thin ROS shell around CommandGate."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__("command_interface", **node_kwargs)
        relay_rate = declare_parameter(self, "state_relay_rate_hz", 200.0,
                                          "Highest rate at which legs_state is relayed as legs_state_com [Hz]",
                                          1.0, 5000.0)
        resend_rate = declare_parameter(self, "command_resend_rate_hz", 20.0,
                                           "Rate at which the latched legs_command is re-sent [Hz]; 0 = never",
                                           0.0, 1000.0)
        timeout = declare_parameter(self, "pattern_timeout_s", 0.5,
                                       "Legs halt when the active pattern is silent this long [s]", 0.05, 10.0)
        watchdog_rate = declare_parameter(self, "watchdog_rate_hz", 50.0,
                                             "Rate of the silent-pattern check [Hz]; the halt comes at most "
                                             "one period after pattern_timeout_s", 20.0, 1000.0)
        limits = CommandLimits(
            max_velocity=declare_parameter(self, "max_leg_velocity", 38.0,
                                              "Largest |velocity| accepted [rad/s]", 0.0, 1000.0),
            max_acceleration=declare_parameter(self, "max_leg_acceleration", 5000.0,
                                                  "Largest acceleration/deceleration accepted [rad/s^2]",
                                                  0.0, 1.0e6),
        )
        self._gate = CommandGate(limits, timeout)
        self._relay_limiter = RelayRateLimiter(relay_rate)

        self._command_pub = self.create_publisher(LegCommand, LEGS_COMMAND, COMMAND_QOS)
        self._state_pub = self.create_publisher(LegState, LEGS_STATE_COM, STATE_QOS)
        self._estop_pub = self.create_publisher(Bool, EMERGENCY_STOP_ACTIVE, LATCHED_QOS)
        self.create_subscription(LegState, LEGS_STATE, self._on_legs_state, RELAY_INPUT_QOS, raw=True)
        self.create_subscription(PatternState, PATTERN_STATE, self._on_pattern_state, ORDER_QOS)
        self.create_service(ChangeGaitPattern, CHANGE_GAIT_PATTERN, self._on_change_gait_pattern)
        self.create_service(LegCommandRequest, LEG_COMMAND_REQUEST, self._on_leg_command_request)
        self.create_service(SetBool, EMERGENCY_STOP, self._on_emergency_stop)
        if resend_rate > 0.0:
            self.create_timer(1.0 / resend_rate, self._resend, clock=actuator_clock(self))
        self.create_timer(1.0 / watchdog_rate, self._check_silence, clock=steady_clock())
        self._estop_pub.publish(Bool(data=False))
        self._publish(self._gate.set_active(""))
        self.get_logger().info(f"command interface up: relay <= {relay_rate:g} Hz, re-send {resend_rate:g} Hz, "
                               f"pattern timeout {timeout:g} s")

    # ----------------------------------------------------------------- services
    def _on_change_gait_pattern(self, request: ChangeGaitPattern.Request,
                                response: ChangeGaitPattern.Response) -> ChangeGaitPattern.Response:
        name = request.name
        if name and not PATTERN_NAME_PATTERN.match(name):
            response.ans = ChangeAnswer.INVALID_NAME
            response.message = f"invalid pattern name {name!r}"
            return response
        self._publish(self._gate.set_active(name))
        response.ans = ChangeAnswer.SUCCESS
        response.message = f"active pattern: {name or 'none'}; legs halted"
        return response

    def _on_leg_command_request(self, request: LegCommandRequest.Request,
                                response: LegCommandRequest.Response) -> LegCommandRequest.Response:
        code, message, published = self._gate.request(request.gait_pattern_name,
                                                       LegCommandSet.from_message(request))
        if published is not None:
            self._publish(published)
        response.ans = int(code)
        response.message = message
        return response

    def _on_emergency_stop(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if request.data:
            self._publish(self._gate.engage_emergency_stop())
            self.get_logger().warning("EMERGENCY STOP engaged: legs halted, commands refused")
            response.message = "emergency stop engaged: legs halted, every command refused until released"
        else:
            self._gate.release_emergency_stop()
            self.get_logger().info("emergency stop released")
            response.message = "emergency stop released; legs stay halted until the active pattern commands"
        self._estop_pub.publish(Bool(data=self._gate.emergency_stop))
        response.success = True
        return response

    # ----------------------------------------------------------------- topics and timers
    def _on_pattern_state(self, message: PatternState) -> None:
        self._gate.heard_from(message.pattern_name, running=message.status != PatternState.STATUS_STOPPED)

    def _on_legs_state(self, raw: bytes) -> None:
        # Slots on the states' own stamps (the actuator's clock, exact whatever the /clock rate);
        # the node clock for unstamped states.
        now_ns = header_stamp_ns(raw) or self.get_clock().now().nanoseconds
        if not self._relay_limiter.due(now_ns):
            return
        message = deserialize_message(raw, LegState)
        if not has_six_legs(message):
            self.get_logger().warning(f"dropping a legs_state with array sizes {len(message.pos)}/"
                                      f"{len(message.vel)}/{len(message.torq)} (6 expected)",
                                      throttle_duration_sec=5.0)
            return
        self._relay_limiter.relayed(now_ns)
        self._state_pub.publish(raw)

    def _resend(self) -> None:
        self._publish(self._gate.repeat())

    def _check_silence(self) -> None:
        published = self._gate.check_silence()
        if published is not None:
            self.get_logger().warning(f"active pattern {self._gate.active_pattern} silent for more than "
                                      f"{self._gate.pattern_timeout:g} s: legs halted")
            self._publish(published)

    def _publish(self, published: Published) -> None:
        self._command_pub.publish(command_message(published.table, published.source_pattern,
                                                            self.get_clock().now().to_msg()))


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(CommandInterfaceNode, args)


if __name__ == "__main__":
    main()
