"""GaitCommander: a Python API for driving the gait controller, in the spirit of nav2_simple_commander.

    commander = GaitCommander()
    commander.wait_for_patterns(["check_mode"])
    print(commander.start("check_mode", "velocity: 2.0").message)
    commander.pause("check_mode"); commander.resume("check_mode"); commander.stop("check_mode")

It owns a node spun by its own executor thread, so its calls block the caller only.
Used by the demo, the tests and the teleoperation front ends. A front end on another machine than
the robot gives an `operator_id` (operator_identity): the commander then sends it with every order
and publishes its operator_heartbeat, so a walk it orders stops when its link dies
(operator_watch.py), and `link()` says whether the robot hears it.
"""

from __future__ import annotations

import os
import socket
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

import rclpy
from std_srvs.srv import SetBool

from clhero_core.ros.qos import LATCHED_QOS, STREAM_QOS
from clhero_core.ros.services import AsyncCaller, call_blocking
from clhero_core.ros.spinning import SpinThread, steady_clock
from clhero_core.ros.topics import (EMERGENCY_STOP, GAIT_MANAGER_STATUS, GAIT_PATTERN_CONTROL, OPERATOR_HEARTBEAT,
    OPERATOR_LINK)
from clhero_msgs.msg import GaitManagerStatus, OperatorHeartbeat, OperatorLink
from clhero_msgs.srv import GaitPatternControl

from clhero_core.lockstep import ACT_ON_ARRIVAL

from .response_codes import Order

#: ans of an order that got no answer at all (not a GaitPatternControl code).
NO_ANSWER = -1
#: Default wait for a service to be found and to answer [s] (start orders may wait for the
#: gait pattern interface to discover the command interface at start-up).
DEFAULT_TIMEOUT_S = 7.0
#: Period of an operator's heartbeat [s]: five within the robot's default operator_timeout_s.
OPERATOR_HEARTBEAT_PERIOD_S = 0.2


def operator_identity(front_end: str) -> str:
    """A name for this front end unique on the graph: front end, host and process."""
    return f"{front_end}@{socket.gethostname()}:{os.getpid()}"


@dataclass(frozen=True)
class LinkState:
    """What an operator knows of its link: whether the robot's operator_link keeps coming, and
    whether it lists this operator as heard."""

    robot_silence_s: float  # since the last operator_link arrived (inf: never)
    heard_by_robot: bool  # the last operator_link lists this operator within the robot's timeout

    def describe(self, timeout_s: float) -> str:
        if self.robot_silence_s > timeout_s:
            return ("link: no robot heard yet" if self.robot_silence_s == float("inf")
                    else f"link LOST: robot not heard for {self.robot_silence_s:.1f} s")
        return "link: ok" if self.heard_by_robot else "link: the robot does not hear us"


@dataclass(frozen=True)
class OrderResult:
    code: int
    message: str
    #: The id of the last order the call sent (PatternCommand.order_id; 0 when none was sent).
    order_id: int = 0

    @property
    def ok(self) -> bool:
        return self.code == GaitPatternControl.Response.SUCCESS


class GaitCommander:
    """Orders, status and emergency stop of a running gait controller."""

    def __init__(self, node_name: str = "gait_commander", namespace: str = "",
                 context: Optional[rclpy.context.Context] = None, operator_id: str = "",
                 heartbeat_period_s: float = OPERATOR_HEARTBEAT_PERIOD_S) -> None:
        """operator_id: "" for a program on the robot itself; a front end elsewhere names itself
        (operator_identity) and is watched by the robot through its heartbeat."""
        self.node = rclpy.create_node(node_name, namespace=namespace, context=context,
                                      start_parameter_services=False)
        self.operator_id = operator_id
        #: In step with a lockstep simulation (set by the script that drives it): the tick every
        #: order is decided on [ns] and who is told the id of each order sent.
        self.decided_at: Optional[Callable[[], int]] = None
        self.on_order_sent: Optional[Callable[[int], None]] = None
        self._control = self.node.create_client(GaitPatternControl, GAIT_PATTERN_CONTROL)
        self._estop = self.node.create_client(SetBool, EMERGENCY_STOP)
        self._status_condition = threading.Condition()
        self._status: Optional[GaitManagerStatus] = None
        self._link: Optional[tuple[float, OperatorLink]] = None  # (arrival on the monotonic clock, message)
        self.node.create_subscription(GaitManagerStatus, GAIT_MANAGER_STATUS, self._on_status, LATCHED_QOS)
        if operator_id:
            self._heartbeat_pub = self.node.create_publisher(OperatorHeartbeat, OPERATOR_HEARTBEAT, STREAM_QOS)
            self._heartbeats = 0
            self.node.create_subscription(OperatorLink, OPERATOR_LINK, self._on_link, STREAM_QOS)
            self.node.create_timer(heartbeat_period_s, self._beat, clock=steady_clock())
        #: Orders that do not wait (order_async): answered on this commander's spin thread.
        self._async = AsyncCaller(self.node, GaitPatternControl, GAIT_PATTERN_CONTROL)
        self.node.create_timer(AsyncCaller.CHECK_PERIOD_S, self._async.check, clock=steady_clock())
        self._spinner = SpinThread([self.node], name=f"{node_name}_spin")

    def _beat(self) -> None:
        beat = OperatorHeartbeat(operator_id=self.operator_id, sequence=self._heartbeats % 2**32)
        beat.stamp = self.node.get_clock().now().to_msg()
        self._heartbeat_pub.publish(beat)
        self._heartbeats += 1

    def _on_link(self, message: OperatorLink) -> None:
        self._link = (time.monotonic(), message)

    def _on_status(self, message: GaitManagerStatus) -> None:
        with self._status_condition:
            self._status = message
            self._status_condition.notify_all()

    # ----------------------------------------------------------------- orders
    def order(self, pattern_name: str, order: str, args: str = "", timeout: float = DEFAULT_TIMEOUT_S,
              act_after_ns: int = ACT_ON_ARRIVAL) -> OrderResult:
        """Send one gait_pattern_control order and return its answer. act_after_ns: in a lockstep
        simulation, the tick the order was decided on (it acts at the next one)."""
        if not self._control.wait_for_service(timeout_sec=timeout):
            return OrderResult(NO_ANSWER, f"{GAIT_PATTERN_CONTROL} is not available")
        response = call_blocking(self._control, self._request(pattern_name, order, args, act_after_ns), timeout)
        return self._result(response, timeout)

    def order_async(self, pattern_name: str, order: str, args: str, on_result: Callable[[OrderResult], None],
                    timeout: float = DEFAULT_TIMEOUT_S) -> None:
        """order() without waiting, for a node whose timers must not wait (docs/design-notes.md §5):
        on_result(answer) on this commander's spin thread, NO_ANSWER after `timeout` (the service
        not found, or silent)."""
        self._async.call(self._request(pattern_name, order, args, ACT_ON_ARRIVAL),
                         lambda response: on_result(self._result(response, timeout)), timeout, timeout)

    def _request(self, pattern_name: str, order: str, args: str, act_after_ns: int) -> GaitPatternControl.Request:
        if act_after_ns == ACT_ON_ARRIVAL and self.decided_at is not None:
            act_after_ns = self.decided_at()
        return GaitPatternControl.Request(pattern_name=pattern_name, order=order, args=args,
                                          operator_id=self.operator_id, act_after_ns=int(act_after_ns))

    def _result(self, response: Optional[GaitPatternControl.Response], timeout: float) -> OrderResult:
        if response is None:
            return OrderResult(NO_ANSWER, f"no answer from {GAIT_PATTERN_CONTROL} within {timeout:g} s")
        if response.order_id and self.on_order_sent is not None:
            self.on_order_sent(response.order_id)
        return OrderResult(response.ans, response.message, response.order_id)

    def start(self, pattern_name: str, args: str = "") -> OrderResult:
        return self.order(pattern_name, Order.START, args)

    def stop(self, pattern_name: str) -> OrderResult:
        return self.order(pattern_name, Order.STOP)

    def pause(self, pattern_name: str) -> OrderResult:
        return self.order(pattern_name, Order.PAUSE)

    def resume(self, pattern_name: str) -> OrderResult:
        return self.order(pattern_name, Order.CONTINUE)

    def update_args(self, pattern_name: str, args: str) -> OrderResult:
        return self.order(pattern_name, Order.UPDATE_ARGS, args)

    def force_state(self, pattern_name: str, state_id: int | str) -> OrderResult:
        return self.order(pattern_name, Order.FORCE_STATE, str(state_id))

    def set_emergency_stop(self, engaged: bool, timeout: float = DEFAULT_TIMEOUT_S) -> tuple[bool, str]:
        """Engage (True) or release (False) the command interface's emergency stop."""
        if not self._estop.wait_for_service(timeout_sec=timeout):
            return False, f"{EMERGENCY_STOP} is not available"
        response = call_blocking(self._estop, SetBool.Request(data=engaged), timeout)
        if response is None:
            return False, f"no answer from {EMERGENCY_STOP}"
        return response.success, response.message

    # ----------------------------------------------------------------- status
    def link(self) -> LinkState:
        """The link as this operator sees it (only with an operator_id)."""
        if self._link is None:
            return LinkState(float("inf"), False)
        arrival, message = self._link
        heard = dict(zip(message.operator_ids, message.silence_s))
        return LinkState(time.monotonic() - arrival,
                         heard.get(self.operator_id, float("inf")) <= message.operator_timeout_s)

    def status(self) -> Optional[GaitManagerStatus]:
        with self._status_condition:
            return self._status

    def wait_for_status(self, predicate: Callable[[GaitManagerStatus], bool],
                        timeout: float) -> Optional[GaitManagerStatus]:
        """Wait until the latest status satisfies predicate; None on timeout."""
        deadline = time.monotonic() + timeout
        with self._status_condition:
            while self._status is None or not predicate(self._status):
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    return None
                self._status_condition.wait(remaining)
            return self._status

    def wait_for_patterns(self, pattern_names: Iterable[str], timeout: float = 30.0) -> bool:
        """Wait until every named pattern is registered."""
        wanted = set(pattern_names)
        return self.wait_for_status(lambda s: wanted <= set(s.registered_patterns), timeout) is not None

    def close(self) -> None:
        self._spinner.stop()
        self.node.destroy_node()
