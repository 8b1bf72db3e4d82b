"""Gait Pattern Interface node: registers gait patterns and arbitrates the active one.

Services `register_gait_pattern` and `gait_pattern_control` (start, stop, pause, continue,
update_args, force_state); broadcasts orders on `pattern_command`; tells the command interface
the active pattern through `change_gait_pattern`; publishes `gait_manager_status` latched on
every change; unregisters patterns whose node left the graph (halting the legs if it was active).
Watches the operators (operator_watch.py): `operator_heartbeat` in, a walk stopped when the
operator that ordered it is silent for `operator_timeout_s`; `operator_link` (who is heard, how
long ago) and `/diagnostics` out at `operator_link_rate_hz`.

The order callbacks wait (at most command_interface_timeout_s) for the command interface's answer,
so this node must not share an executor with the command interface: give it its own process or
its own executor thread (the EventsExecutor runs no coroutine callbacks).
"""

from __future__ import annotations

import time
from typing import Optional

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.time import Time

from clhero_core.lockstep import ACT_ON_ARRIVAL
from clhero_core.ros.parameters import LiveParameter, declare_parameter
from clhero_core.ros.qos import LATCHED_QOS, ORDER_HISTORY_QOS, ORDER_QOS, STREAM_QOS
from clhero_core.ros.services import ServiceCaller, fully_qualified_names
from clhero_core.ros.spinning import run_node_main, steady_clock
from clhero_core.ros.topics import (CHANGE_GAIT_PATTERN, DIAGNOSTICS, GAIT_MANAGER_STATUS, GAIT_PATTERN_CONTROL,
    OPERATOR_HEARTBEAT, OPERATOR_LINK, PATTERN_COMMAND, PATTERN_STATE, REGISTER_GAIT_PATTERN)
from clhero_msgs.msg import (GaitManagerStatus, OperatorHeartbeat, OperatorLink, PatternCommand, PatternInfo,
    PatternState)
from clhero_msgs.srv import ChangeGaitPattern, GaitPatternControl, RegisterGaitPattern

from .fsm import PatternStatus
from .gait_manager import DEFAULT_OPERATOR_TIMEOUT_S, GaitManager
from .operator_watch import OperatorWatch
from .pattern_arg_messages import (constraint_to_message, declaration_to_spec, message_to_constraint,
    spec_to_declaration)
from .response_codes import ChangeAnswer, RegisterAnswer


#: /diagnostics warns once the walk's operator has been silent for this share of operator_timeout_s.
OPERATOR_LATE_SHARE = 0.5


def _time_msg(seconds: float) -> TimeMsg:
    return Time(nanoseconds=int(seconds * 1e9)).to_msg()


class GaitPatternInterfaceNode(Node):
    """Thin ROS shell around GaitManager."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__("gait_pattern_interface", **node_kwargs)
        self._ci_timeout = declare_parameter(
            self, "command_interface_timeout_s", 1.0,
            "How long to wait for the command interface to confirm a change of pattern [s]", 0.01, 30.0)
        self._ci_discovery_timeout = declare_parameter(
            self, "command_interface_discovery_timeout_s", 5.0,
            "How long an order waits for the command interface to be discovered (start-up) [s]", 0.0, 60.0)
        check_period = declare_parameter(
            self, "liveness_check_period_s", 0.5, "Period of the check for vanished pattern nodes [s]", 0.05, 60.0)
        self._liveness_timeout = declare_parameter(
            self, "pattern_liveness_timeout_s", 2.0,
            "A pattern whose node is not in the graph and silent this long is unregistered [s]", 0.1, 600.0,
            live=LiveParameter(self._set_liveness_timeout))

        self._order_pub = self.create_publisher(PatternCommand, PATTERN_COMMAND, ORDER_HISTORY_QOS)
        self._status_pub = self.create_publisher(GaitManagerStatus, GAIT_MANAGER_STATUS, LATCHED_QOS)
        self._ci = ServiceCaller(self, ChangeGaitPattern, CHANGE_GAIT_PATTERN)
        operator_timeout = declare_parameter(
            self, "operator_timeout_s", DEFAULT_OPERATOR_TIMEOUT_S,
            "Silence of the operator that ordered the walk that stops it [s]", 0.1, 60.0,
            live=LiveParameter(self._set_operator_timeout))
        operator_check_rate = declare_parameter(
            self, "operator_check_rate_hz", 20.0, "Check of the walk's operator [Hz]", 1.0, 200.0)
        link_rate = declare_parameter(
            self, "operator_link_rate_hz", 2.0, "operator_link and /diagnostics [Hz]", 0.1, 50.0)
        self._order_id = 0  # the last order's id (PatternCommand.order_id)
        self._act_after_ns = ACT_ON_ARRIVAL  # of the orders the call being served sends
        self._manager = GaitManager(self._set_active_at_command_interface, self._send_order,
                                    operators=OperatorWatch(operator_timeout))
        self._link_pub = self.create_publisher(OperatorLink, OPERATOR_LINK, STREAM_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_subscription(OperatorHeartbeat, OPERATOR_HEARTBEAT, self._on_operator_heartbeat, STREAM_QOS)
        self.create_timer(1.0 / operator_check_rate, self._check_operator, clock=steady_clock())
        self.create_timer(1.0 / link_rate, self._publish_link, clock=steady_clock())
        self.create_subscription(PatternState, PATTERN_STATE, self._on_pattern_state, ORDER_QOS)
        self.create_service(RegisterGaitPattern, REGISTER_GAIT_PATTERN, self._on_register)
        self.create_service(GaitPatternControl, GAIT_PATTERN_CONTROL, self._on_control)
        self.create_timer(check_period, self._check_liveness, clock=steady_clock())
        self._publish_status()
        self.get_logger().info("gait pattern interface up")

    # ----------------------------------------------------------------- parameters at run time
    def _set_liveness_timeout(self, timeout_s: float) -> None:
        self._liveness_timeout = timeout_s
        self.get_logger().info(f"pattern_liveness_timeout_s set to {timeout_s:g} s")

    def _set_operator_timeout(self, timeout_s: float) -> None:
        self._manager.operators.timeout_s = timeout_s  # judged at the next check (operator_check_rate_hz)
        self.get_logger().info(f"operator_timeout_s set to {timeout_s:g} s")

    # ----------------------------------------------------------------- actions given to the core
    def _set_active_at_command_interface(self, name: str) -> tuple[bool, str]:
        response = self._ci.call(ChangeGaitPattern.Request(name=name), self._ci_timeout, self._ci_discovery_timeout)
        if response is None:
            return False, f"no answer from {CHANGE_GAIT_PATTERN} (is the command interface running?)"
        return response.ans == ChangeAnswer.SUCCESS, response.message

    def _send_order(self, pattern_name: str, order: str, args: str) -> None:
        self._order_id += 1
        message = PatternCommand(pattern_name=pattern_name, order=order, args=args, order_id=self._order_id,
                                 act_after_ns=self._act_after_ns)
        message.header.stamp = self.get_clock().now().to_msg()
        self._order_pub.publish(message)

    # ----------------------------------------------------------------- services
    def _on_register(self, request: RegisterGaitPattern.Request,
                     response: RegisterGaitPattern.Response) -> RegisterGaitPattern.Response:
        try:
            specs = [declaration_to_spec(declaration) for declaration in request.args]
            constraints = [message_to_constraint(message) for message in request.constraints]
        except ValueError as error:
            response.ans, response.message = RegisterAnswer.INVALID_DECLARATION, str(error)
            return response
        answer = self._manager.register(request.pattern_name, request.node_name, request.state_ids, specs,
                                        constraints)
        response.ans, response.message = int(answer.code), answer.message
        response.last_order_id = self._order_id
        if answer.ok:
            self.get_logger().info(f"register: {answer.message}")
            self._publish_status()
        else:
            self.get_logger().warning(f"register refused: {answer.message}")
        return response

    def _on_control(self, request: GaitPatternControl.Request,
                    response: GaitPatternControl.Response) -> GaitPatternControl.Response:
        sent_before = self._order_id
        self._act_after_ns = request.act_after_ns  # a script in step names the tick it decided on
        try:
            answer = self._manager.handle(request.pattern_name, request.order, request.args, request.operator_id)
        finally:
            self._act_after_ns = ACT_ON_ARRIVAL  # the node's own orders (a lost operator) act on arrival
        response.ans, response.message = int(answer.code), answer.message
        response.order_id = self._order_id if self._order_id > sent_before else 0
        source = f" from {request.operator_id}" if request.operator_id else ""
        self.get_logger().info(f"{request.order} {request.pattern_name!r}{source} -> {int(answer.code)}: "
                               f"{answer.message}")
        if answer.ok or answer.code == GaitPatternControl.Response.COMMAND_INTERFACE_UNAVAILABLE:
            self._publish_status()
        return response

    # ----------------------------------------------------------------- monitoring
    def _on_pattern_state(self, message: PatternState) -> None:
        try:
            status = PatternStatus(message.status)
        except ValueError:
            return
        if self._manager.pattern_reported(message.pattern_name, status, message.active_state):
            self._publish_status()

    def _on_operator_heartbeat(self, message: OperatorHeartbeat) -> None:
        self._manager.operator_heard(message.operator_id)

    def _check_operator(self) -> None:
        if self._manager.check_operator():
            self.get_logger().error(self._manager.last_event)  # once: the walk is stopped and untied
            self._publish_status()

    def _publish_link(self) -> None:
        operators = self._manager.operators
        heard = operators.heard_lately(self._manager.monotonic())
        link = OperatorLink(walk_operator_id=operators.walk_operator, operator_ids=[name for name, _ in heard],
                            silence_s=[silence for _, silence in heard],
                            operator_timeout_s=operators.timeout_s)
        link.header.stamp = self.get_clock().now().to_msg()
        self._link_pub.publish(link)
        walk_silence = dict(heard).get(operators.walk_operator, 0.0) if operators.walk_operator else 0.0
        late = walk_silence > OPERATOR_LATE_SHARE * operators.timeout_s
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if late else DiagnosticStatus.OK, name="gait_pattern_interface: operators",
            hardware_id="clhero",
            message=(f"the walk's operator {operators.walk_operator} silent for {walk_silence:.1f} s" if late else
                     f"walk tied to {operators.walk_operator}" if operators.walk_operator else
                     "no walk tied to an operator"),
            values=[KeyValue(key="walk operator", value=operators.walk_operator or "-"),
                    KeyValue(key="operator_timeout_s", value=f"{operators.timeout_s:g}"),
                    KeyValue(key="last event", value=self._manager.last_event)]
            + [KeyValue(key=f"silence of {name} [s]", value=f"{silence:.2f}") for name, silence in heard])
        diagnostics = DiagnosticArray(status=[status])
        diagnostics.header.stamp = link.header.stamp
        self._diagnostics_pub.publish(diagnostics)

    def _check_liveness(self) -> None:
        if not self._manager.patterns:
            return
        gone = self._manager.prune(fully_qualified_names(self), self._liveness_timeout)
        if gone:
            self.get_logger().warning(self._manager.last_event)
            self._publish_status()

    def _publish_status(self) -> None:
        snapshot = self._manager.snapshot()
        status = GaitManagerStatus(
            registered_patterns=[pattern.name for pattern in snapshot.patterns],
            patterns=[PatternInfo(pattern_name=p.name, node_name=p.node_name, state_ids=list(p.state_ids),
                                  args=[spec_to_declaration(spec) for spec in p.args.specs.values()],
                                  constraints=[constraint_to_message(c) for c in p.args.constraints],
                                  current_args=p.args.format())
                      for p in snapshot.patterns],
            active_pattern=snapshot.active_pattern,
            active_state=snapshot.active_state,
            paused=snapshot.paused,
            walk_operator_id=snapshot.walk_operator,
            last_transition_time=_time_msg(snapshot.last_transition_time),
            last_event=snapshot.last_event,
        )
        status.header.stamp = _time_msg(time.time())
        self._status_pub.publish(status)

    def destroy_node(self) -> None:
        self._ci.destroy()
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(GaitPatternInterfaceNode, args)


if __name__ == "__main__":
    main()
