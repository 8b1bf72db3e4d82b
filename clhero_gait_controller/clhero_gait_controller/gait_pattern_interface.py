"""Gait Pattern Interface node: registers gait patterns and arbitrates the active one.

Services `register_gait_pattern` and `gait_pattern_control` (start, stop, pause, continue,
update_args, force_state); broadcasts orders on `pattern_command`; tells the command interface
the active pattern through `change_gait_pattern`; publishes `gait_manager_status` latched on
every change; unregisters patterns whose node left the graph (halting the legs if it was active).
Watches the operators (operator_watch.py): `operator_heartbeat` in, a walk stopped when the
operator that ordered it is silent for `operator_timeout_s`; `operator_link` (who is heard, how
long ago) and `/diagnostics` out at `operator_link_rate_hz`.

Its timers never wait (docs/design-notes.md §5): the command interface is asked without waiting
(AsyncCaller) and an order that needs its answer is answered when it comes. The two order services
live on a node of their own, `gait_pattern_interface_orders`, spun by a thread of its own: each of
their callbacks waits there for its order's answer, while this node's executor goes on checking
the operator, the patterns' liveness and publishing operator_link. The manager is shared by both
threads under one lock, never held while anything waits.
"""

from __future__ import annotations

import threading
import time
from typing import Optional

import rclpy

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time

from clhero_core.lockstep import ACT_ON_ARRIVAL
from clhero_core.ros.parameters import LiveParameter, declare_parameter
from clhero_core.ros.qos import LATCHED_QOS, ORDER_HISTORY_QOS, ORDER_QOS, STREAM_QOS
from clhero_core.ros.services import AsyncCaller, fully_qualified_names
from clhero_core.ros.spinning import SpinThread, run_node_main, steady_clock
from clhero_core.ros.topics import (CHANGE_GAIT_PATTERN, DIAGNOSTICS, GAIT_MANAGER_STATUS, GAIT_PATTERN_CONTROL,
    OPERATOR_HEARTBEAT, OPERATOR_LINK, PATTERN_COMMAND, PATTERN_STATE, REGISTER_GAIT_PATTERN)
from clhero_msgs.msg import (GaitManagerStatus, OperatorHeartbeat, OperatorLink, PatternCommand, PatternInfo,
    PatternState)
from clhero_msgs.srv import ChangeGaitPattern, GaitPatternControl, RegisterGaitPattern

from .fsm import PatternStatus
from .gait_manager import DEFAULT_OPERATOR_TIMEOUT_S, Answer, GaitManager, SwitchDone
from .operator_watch import OperatorWatch
from .pattern_arg_messages import (constraint_to_message, declaration_to_spec, message_to_constraint,
    spec_to_declaration)
from .response_codes import ChangeAnswer, ControlAnswer, RegisterAnswer


#: /diagnostics warns once the walk's operator has been silent for this share of operator_timeout_s.
OPERATOR_LATE_SHARE = 0.5


#: How much longer than the command interface's timeouts an order waits for its answer [s] (the
#: answer always comes by then: AsyncCaller gives up at those timeouts).
ANSWER_MARGIN_S = 1.0


class ServedCall:
    """One gait_pattern_control call being served: its orders' act_after_ns and last id, and its
    answer (from the manager, at once or once the command interface answered)."""

    def __init__(self, act_after_ns: int) -> None:
        self.act_after_ns = act_after_ns
        self.last_order_id = 0  # 0: it sent no order
        self._answer: Optional[Answer] = None
        self._answered = threading.Event()

    def answer(self, answer: Answer) -> None:
        self._answer = answer
        self._answered.set()

    def wait(self, timeout_s: float) -> Answer:
        if self._answered.wait(timeout_s) and self._answer is not None:
            return self._answer
        return Answer(ControlAnswer.COMMAND_INTERFACE_UNAVAILABLE,
                      f"no answer within {timeout_s:g} s: the order's outcome is unknown; check gait_manager_status")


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
        self._ci = AsyncCaller(self, ChangeGaitPattern, CHANGE_GAIT_PATTERN)
        operator_timeout = declare_parameter(
            self, "operator_timeout_s", DEFAULT_OPERATOR_TIMEOUT_S,
            "Silence of the operator that ordered the walk that stops it [s]", 0.1, 60.0,
            live=LiveParameter(self._set_operator_timeout))
        operator_check_rate = declare_parameter(
            self, "operator_check_rate_hz", 20.0, "Check of the walk's operator [Hz]", 1.0, 200.0)
        link_rate = declare_parameter(
            self, "operator_link_rate_hz", 2.0, "operator_link and /diagnostics [Hz]", 0.1, 50.0)
        self._order_id = 0  # the last order's id (PatternCommand.order_id)
        #: The manager and what goes with it (the order ids, the call being served), shared by this
        #: node's executor and the order services' thread; never held while anything waits.
        self._lock = threading.RLock()
        self._serving: Optional[ServedCall] = None  # the call whose orders are being sent, if any
        self._manager = GaitManager(self._set_active_at_command_interface, self._send_order,
                                    operators=OperatorWatch(operator_timeout))
        self._link_pub = self.create_publisher(OperatorLink, OPERATOR_LINK, STREAM_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_subscription(OperatorHeartbeat, OPERATOR_HEARTBEAT, self._on_operator_heartbeat, STREAM_QOS)
        self.create_timer(1.0 / operator_check_rate, self._check_operator, clock=steady_clock())
        self.create_timer(1.0 / link_rate, self._publish_link, clock=steady_clock())
        self.create_subscription(PatternState, PATTERN_STATE, self._on_pattern_state, ORDER_QOS)
        self.create_timer(check_period, self._check_liveness, clock=steady_clock())
        self.create_timer(AsyncCaller.CHECK_PERIOD_S, self._ci.check, clock=steady_clock())
        self._publish_status()
        # Wall time: its callbacks only wait for answers; on sim time it would handle every /clock.
        self._orders_node = rclpy.create_node(f"{self.get_name()}_orders", namespace=self.get_namespace(),
                                              context=self.context, start_parameter_services=False,
                                              parameter_overrides=[Parameter("use_sim_time", value=False)])
        self._orders_node.create_service(RegisterGaitPattern, REGISTER_GAIT_PATTERN, self._on_register)
        self._orders_node.create_service(GaitPatternControl, GAIT_PATTERN_CONTROL, self._on_control)
        self._orders_spinner = SpinThread([self._orders_node], name=f"{self.get_name()}_orders")
        self.get_logger().info("gait pattern interface up")

    # ----------------------------------------------------------------- parameters at run time
    def _set_liveness_timeout(self, timeout_s: float) -> None:
        self._liveness_timeout = timeout_s
        self.get_logger().info(f"pattern_liveness_timeout_s set to {timeout_s:g} s")

    def _set_operator_timeout(self, timeout_s: float) -> None:
        self._manager.operators.timeout_s = timeout_s  # judged at the next check (operator_check_rate_hz)
        self.get_logger().info(f"operator_timeout_s set to {timeout_s:g} s")

    # ----------------------------------------------------------------- actions given to the core
    def _set_active_at_command_interface(self, name: str, done: SwitchDone) -> None:
        """change_gait_pattern without waiting: done(ok, message) on this node's executor thread, as
        part of the call that asked (its orders carry that call's act_after_ns and id)."""
        serving = self._serving

        def on_response(response: Optional[ChangeGaitPattern.Response]) -> None:
            with self._lock:
                before, self._serving = self._serving, serving
                try:
                    if response is None:
                        done(False, f"no answer from {CHANGE_GAIT_PATTERN} within {self._ci_timeout:g} s (is the "
                                    "command interface running?)")
                    else:
                        done(response.ans == ChangeAnswer.SUCCESS, response.message)
                finally:
                    self._serving = before
                self._publish_status()

        self._ci.call(ChangeGaitPattern.Request(name=name), on_response, self._ci_timeout, self._ci_discovery_timeout)

    def _send_order(self, pattern_name: str, order: str, args: str) -> None:
        serving = self._serving
        self._order_id += 1
        act_after_ns = serving.act_after_ns if serving is not None else ACT_ON_ARRIVAL  # own orders: on arrival
        if serving is not None:
            serving.last_order_id = self._order_id
        message = PatternCommand(pattern_name=pattern_name, order=order, args=args, order_id=self._order_id,
                                 act_after_ns=act_after_ns)
        message.header.stamp = self.get_clock().now().to_msg()
        self._order_pub.publish(message)

    # ----------------------------------------------------------------- services (the orders' thread)
    def _on_register(self, request: RegisterGaitPattern.Request,
                     response: RegisterGaitPattern.Response) -> RegisterGaitPattern.Response:
        try:
            specs = [declaration_to_spec(declaration) for declaration in request.args]
            constraints = [message_to_constraint(message) for message in request.constraints]
        except ValueError as error:
            response.ans, response.message = RegisterAnswer.INVALID_DECLARATION, str(error)
            return response
        with self._lock:
            answer = self._manager.register(request.pattern_name, request.node_name, request.state_ids, specs,
                                            constraints, request.instance_id, self._order_id)
            # a repeated registration gets the first one's answer: the orders since are its own
            response.last_order_id = self._manager.registered_order_id(request.pattern_name) if answer.ok \
                else self._order_id
            if answer.ok:
                self._publish_status()
        response.ans, response.message = int(answer.code), answer.message
        if answer.ok:
            self.get_logger().info(f"register: {answer.message}")
        else:
            self.get_logger().warning(f"register refused: {answer.message}")
        return response

    def _on_control(self, request: GaitPatternControl.Request,
                    response: GaitPatternControl.Response) -> GaitPatternControl.Response:
        call = ServedCall(act_after_ns=request.act_after_ns)  # a script in step names the tick it decided on
        with self._lock:
            self._serving = call
            try:
                self._manager.handle(request.pattern_name, request.order, request.args, request.operator_id,
                                     on_answer=call.answer)
            finally:
                self._serving = None
        answer = call.wait(self._ci_timeout + self._ci_discovery_timeout + ANSWER_MARGIN_S)
        response.ans, response.message = int(answer.code), answer.message
        response.order_id = call.last_order_id
        source = f" from {request.operator_id}" if request.operator_id else ""
        self.get_logger().info(f"{request.order} {request.pattern_name!r}{source} -> {int(answer.code)}: "
                               f"{answer.message}")
        if answer.ok or answer.code == GaitPatternControl.Response.COMMAND_INTERFACE_UNAVAILABLE:
            with self._lock:
                self._publish_status()
        return response

    # ----------------------------------------------------------------- monitoring
    def _on_pattern_state(self, message: PatternState) -> None:
        try:
            status = PatternStatus(message.status)
        except ValueError:
            return
        with self._lock:
            if self._manager.pattern_reported(message.pattern_name, status, message.active_state):
                self._publish_status()

    def _on_operator_heartbeat(self, message: OperatorHeartbeat) -> None:
        with self._lock:
            self._manager.operator_heard(message.operator_id)

    def _check_operator(self) -> None:
        with self._lock:
            if self._manager.check_operator():
                self.get_logger().error(self._manager.last_event)  # once: the walk is stopped and untied
                self._publish_status()

    def _publish_link(self) -> None:
        with self._lock:
            self._publish_link_locked()

    def _publish_link_locked(self) -> None:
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
        live = fully_qualified_names(self)  # the graph is read outside the lock
        with self._lock:
            if not self._manager.patterns:
                return
            gone = self._manager.prune(live, self._liveness_timeout)
            if gone:
                self.get_logger().warning(self._manager.last_event)
                self._publish_status()

    def _publish_status(self) -> None:
        """gait_manager_status, latched (the caller holds the lock)."""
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
        self._orders_spinner.stop()
        self._orders_node.destroy_node()
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(GaitPatternInterfaceNode, args)


if __name__ == "__main__":
    main()
