"""What every clhero node shell shares: names, QoS, parameters, executors, message conversions.

Only translation lives here; behaviour lives in the ROS-free core modules.
"""

from __future__ import annotations

import faulthandler
import functools
import math
import signal
import struct
import threading
from typing import Any, Callable, Optional, Sequence

import rclpy
from builtin_interfaces.msg import Time as TimeMessage
from rclpy.client import Client
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from clhero_msgs.msg import ArgConstraint as ArgConstraintMessage, ArgDeclaration, LegCommand, LegState
from clhero_msgs.srv import LegCommandRequest

from .leg_commands import LegCommandSet
from .pattern_args import ArgConstraint, ArgSpec
from .robot_geometry import NUMBER_OF_LEGS

# Topic and service names (relative, so that a namespace applies to the whole chain).
LEGS_COMMAND = "legs_command"
LEGS_STATE = "legs_state"
LEGS_STATE_COM = "legs_state_com"
PATTERN_COMMAND = "pattern_command"
PATTERN_STATE = "pattern_state"
GAIT_MANAGER_STATUS = "gait_manager_status"
EMERGENCY_STOP_ACTIVE = "emergency_stop_active"
OFFSET_SETTING = "offset_setting"
REGISTER_GAIT_PATTERN = "register_gait_pattern"
GAIT_PATTERN_CONTROL = "gait_pattern_control"
CHANGE_GAIT_PATTERN = "change_gait_pattern"
LEG_COMMAND_REQUEST = "leg_command_request"
EMERGENCY_STOP = "emergency_stop"

#: Leg commands and orders: reliable, a short queue (never replay a backlog of stale commands).
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: Leg state streams: reliable (lost nothing up to 2-5 kHz here), the newest sample matters.
STATE_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: The command interface's legs_state input: deep enough to hold 100 ms of 200 Hz states, so that a
#: relay that falls behind for a moment (a simulation running ahead, held back only at 50 ms of
#: lag) thins a backlog on its stamps instead of losing relay slots to a full queue.
RELAY_INPUT_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: Status topics: latched, a late subscriber gets the last value.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
#: Orders to patterns: reliable and deep enough for bursts of orders.
ORDER_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)

#: How long an executor waits per spin_once (the EventsExecutor must spin with a finite timeout).
SPIN_TIMEOUT_S = 0.1
#: How long a shutdown waits for a spinning thread to end [s].
THREAD_JOIN_TIMEOUT_S = 2.0


def declare_parameter(node: Node, name: str, default: Any, description: str,
                      minimum: Optional[float] = None, maximum: Optional[float] = None,
                      read_only: bool = False) -> Any:
    """Declare a parameter with a descriptor (and a range for numbers); return its value."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if minimum is not None and maximum is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(minimum), to_value=int(maximum), step=0)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(minimum),
                                                                  to_value=float(maximum), step=0.0)]
    try:
        return node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        # `-p name:=2` for a float parameter arrives as an integer: accept it as the float it means.
        override = node.get_parameter_overrides().get(name) if hasattr(node, "get_parameter_overrides") \
            else getattr(node, "_parameter_overrides", {}).get(name)
        if not (isinstance(default, float) and override is not None and override.type_ == Parameter.Type.INTEGER):
            raise
        return node.declare_parameter(name, float(override.value), descriptor, ignore_override=True).value


def parameter_declarer(node: Node, read_only: bool = False) -> Callable[..., Any]:
    """declare_parameter bound to a node (and to read_only unless a call says otherwise): the short
    `declare(name, default, description, minimum, maximum)` of a node's parameter list."""
    return functools.partial(declare_parameter, node, read_only=read_only)


def steady_clock() -> Clock:
    """A monotonic wall clock for timers that must run whatever the node clock does (watchdogs)."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def actuator_clock(node: Node) -> Clock:
    """The clock an actuator interface judges command silence by: the node clock on sim time
    (the simulation's own time, so a paused simulation trips nothing), else the steady clock.

    The command interface's keep-alive ticks on the same clock, so that its re-sends are as
    frequent for the actuator's watchdog at any real-time factor."""
    if node.get_parameter("use_sim_time").value:
        return node.get_clock()
    return steady_clock()


def make_executor(context: Optional[rclpy.context.Context] = None):
    """One executor per process: the EventsExecutor where this rclpy has it (docs/design-notes.md §5)."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def spin_nodes(nodes: Sequence[Node], keep_running: Callable[[], bool] = lambda: True,
               executor: Any = None) -> None:
    """Spin nodes in one executor until shutdown (Ctrl-C, SIGTERM) or keep_running() is False."""
    context = nodes[0].context
    executor = executor or make_executor(context)
    for node in nodes:
        executor.add_node(node)
    try:
        while context.ok() and keep_running():
            try:
                executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as error:  # a faulty callback must not take the node down
                if not context.ok():
                    break  # shutting down: a callback caught mid-publish by the shutdown is no fault
                nodes[0].get_logger().error(f"callback raised {type(error).__name__}: {error}")
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            executor.remove_node(node)


class SpinThread:
    """Spins nodes (spin_nodes) in a thread of their own until stop()."""

    def __init__(self, nodes: Sequence[Node], executor: Any = None, name: str = "spin") -> None:
        self._running = threading.Event()
        self._running.set()
        self._thread = threading.Thread(target=spin_nodes, args=(list(nodes), self._running.is_set, executor),
                                        name=name, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._running.clear()
        self._thread.join(timeout=THREAD_JOIN_TIMEOUT_S)


def init_for_executable(args: Optional[list[str]] = None) -> None:
    """rclpy.init for a node executable, with Ctrl-C / SIGTERM ending it cleanly.

    rclpy's own handler shuts the context down (the spin loops end) and then chains to Python's
    handler; the default one would raise KeyboardInterrupt wherever the main thread is, which
    inside a C++ callback (a service response being taken) aborts the process. Ours does nothing.
    SIGUSR1 dumps the stack of every thread to stderr (diagnosing a stalled node).
    """
    signal.signal(signal.SIGINT, lambda *_: None)
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # `kill -USR1 <pid>`: every thread's stack
    rclpy.init(args=args)


def run_node_main(node_factory: Callable[[], Node], args: Optional[list[str]] = None) -> None:
    """The main() of a single-node executable."""
    init_for_executable(args)
    node = None
    try:
        node = node_factory()
        spin_nodes([node])
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def call_async_with_event(client: Client, request: Any) -> tuple[Any, threading.Event]:
    """Send a request; the Event is set when the response has arrived."""
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _: done.set())
    return future, done


def wait_for_response(client: Client, future: Any, done: threading.Event, timeout: float) -> Optional[Any]:
    """The response of call_async_with_event, or None (and the request forgotten) on timeout."""
    if not done.wait(timeout):
        client.remove_pending_request(future)
        return None
    return future.result()


def call_blocking(client: Client, request: Any, timeout: float) -> Optional[Any]:
    """Call a service from a thread that is not spinning the client's node; None on timeout.

    The response is delivered by the executor spinning the node in another thread; waiting on
    an Event (not spin_until_future_complete) keeps round trips at about half a millisecond.
    """
    future, done = call_async_with_event(client, request)
    return wait_for_response(client, future, done, timeout)


class ServiceCaller:
    """Blocking service calls usable from inside a callback of another node.

    A node's callback cannot wait for a response its own executor must deliver, so the client
    lives on a private node spun by a private executor thread.
    """

    def __init__(self, owner: Node, service_type: Any, service_name: str) -> None:
        # Wall time: the caller only waits for answers; on sim time it would handle every /clock.
        self._node = rclpy.create_node(f"{owner.get_name()}_caller", namespace=owner.get_namespace(),
                                       context=owner.context, start_parameter_services=False,
                                       parameter_overrides=[Parameter("use_sim_time", value=False)])
        self._client = self._node.create_client(service_type, service_name)
        self._spinner = SpinThread([self._node], SingleThreadedExecutor(context=owner.context),
                                   name=f"{service_name}_caller")

    def call(self, request: Any, timeout: float, discovery_timeout: float = 0.0) -> Optional[Any]:
        """The response, or None when the service was not found within discovery_timeout (or
        timeout, if longer) or did not answer within timeout."""
        if not self._client.service_is_ready() and \
                not self._client.wait_for_service(timeout_sec=max(timeout, discovery_timeout)):
            return None
        return call_blocking(self._client, request, timeout)

    def destroy(self) -> None:
        self._spinner.stop()
        self._node.destroy_node()


# --------------------------------------------------------------------- conversions
def spec_to_declaration(spec: ArgSpec) -> ArgDeclaration:
    return ArgDeclaration(name=spec.name, type=spec.type, default_value=spec.format(spec.default),
                          min_value=float(spec.minimum), max_value=float(spec.maximum),
                          choices=list(spec.choices), unit=spec.unit, description=spec.description)


def declaration_to_spec(declaration: ArgDeclaration) -> ArgSpec:
    """Rebuild an ArgSpec; raises ValueError for an inconsistent declaration."""
    minimum = -math.inf if math.isnan(declaration.min_value) else declaration.min_value
    maximum = math.inf if math.isnan(declaration.max_value) else declaration.max_value
    return ArgSpec.from_text(declaration.name, declaration.type, declaration.default_value,
                             minimum=minimum, maximum=maximum, choices=tuple(declaration.choices),
                             unit=declaration.unit, description=declaration.description)


def constraint_to_message(constraint: ArgConstraint) -> ArgConstraintMessage:
    return ArgConstraintMessage(name=constraint.name, expression=constraint.expression,
                                min_value=float(constraint.minimum), max_value=float(constraint.maximum),
                                unit=constraint.unit, description=constraint.description)


def message_to_constraint(message: ArgConstraintMessage) -> ArgConstraint:
    """Rebuild an ArgConstraint; raises ValueError for a bad expression or limits."""
    minimum = -math.inf if math.isnan(message.min_value) else message.min_value
    maximum = math.inf if math.isnan(message.max_value) else message.max_value
    return ArgConstraint(message.name, message.expression, minimum, maximum, message.unit, message.description)


def command_request(command: LegCommandSet, pattern_name: str) -> LegCommandRequest.Request:
    """A leg_command_request from a pattern's command table."""
    return command.fill_message(LegCommandRequest.Request(gait_pattern_name=pattern_name))


def command_message(command: LegCommandSet, source_pattern: str, stamp: Any) -> LegCommand:
    """The legs_command message of a command table."""
    message = command.fill_message(LegCommand(source_pattern=source_pattern))
    message.header.stamp = stamp
    return message


def received_command(node: Node, message: LegCommand) -> Optional[LegCommandSet]:
    """An actuator interface's reading of a legs_command: the six-leg command, or None (and a
    throttled warning) when its arrays do not hold six values."""
    command = LegCommandSet.from_message(message)
    problem = command.size_problem()
    if problem:
        node.get_logger().warning(f"dropping a {LEGS_COMMAND}: {problem}", throttle_duration_sec=5.0)
        return None
    return command


def stamp_seconds(stamp: Any) -> float:
    """A builtin_interfaces/Time as seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def time_message(seconds: float) -> TimeMessage:
    """Seconds as a builtin_interfaces/Time (the inverse of stamp_seconds, to the nanosecond)."""
    nanoseconds = int(round(seconds * 1e9))
    return TimeMessage(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def header_stamp_ns(raw: bytes) -> Optional[int]:
    """The header stamp [ns] of a serialised message whose first field is a std_msgs/Header.

    Read straight from the CDR bytes (4 bytes of encapsulation, then stamp.sec int32 and
    stamp.nanosec uint32), so a relay can thin a stream on the stamps without deserialising the
    messages it drops. None for a zero stamp (unstamped) or bytes too short to hold one.
    """
    if len(raw) < 12 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    seconds, nanoseconds = struct.unpack_from("<iI" if raw[1] == 1 else ">iI", raw, 4)
    stamp = seconds * 1_000_000_000 + nanoseconds
    return stamp if stamp > 0 else None


def has_six_legs(message: LegState) -> bool:
    """A LegState whose pos, vel and torq arrays all have one value per leg (current: six or none)."""
    return (len(message.pos) == len(message.vel) == len(message.torq) == NUMBER_OF_LEGS
            and len(message.current) in (0, NUMBER_OF_LEGS))


def fully_qualified_names(node: Node) -> set[str]:
    """Fully qualified names of the nodes in the graph."""
    return {(namespace.rstrip("/") + "/" + name) for name, namespace in node.get_node_names_and_namespaces()}
