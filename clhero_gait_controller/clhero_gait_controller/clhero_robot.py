"""The Clhero_robot library: what a gait pattern node is written with.

One concept: the pattern author's robot object (its FSM, orders, leg state and commands, and its
part in a lockstep simulation), around one node.

One ClheroRobot per pattern node. It owns the node, registers the pattern with the gait pattern
interface (retrying until it answers, so start order does not matter), receives its orders,
keeps the latest leg state, builds and sends leg commands, and runs the FSM engine (fsm.py)
in its own thread. A minimal pattern::

    robot = ClheroRobot("my_pattern", args=[ArgSpec("speed", "float", 1.0, 0.0, 6.0, unit="rad/s")])

    def state_1(robot):
        robot.set_leg_position(ALL_LEGS, math.pi / 2, velocity=robot.arg("speed"))
        robot.send_commands()
        for _ in robot.state_loop(rate_hz=100):
            if robot.legs_at(math.pi / 2, tolerance=math.radians(2)):
                robot.transition(1)

    robot.attach_state(1, state_1, initial=True)
    robot.run()

Pause holds the legs (velocity 0) and freezes the FSM; commands sent while paused are kept and
sent with the held ones at continue. Stop forces state 0 and drops pending commands (the command
interface halts the legs).

In a lockstep simulation (`lockstep`, docs/simulation.md "Lockstep") the pattern's time is the
ticks' (the leg states' stamps): a state loop wakes at the first tick at or after its period, an
order acts at the first tick after the one it was decided on, and the process acknowledges each
tick once every pattern's FSM thread has finished acting on it (pattern_ticks.py).
"""

from __future__ import annotations

import contextlib
import math
import threading
import uuid
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Optional, Sequence

import rclpy
from rclpy.clock import ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from clhero_core.angles import all_near, wrap_to_2pi
from clhero_core.gait_params import load_gait_params
from clhero_core.leg_commands import DEFAULT_ACCELERATION, DEFAULT_VELOCITY, LegCommandSet
from clhero_core.lockstep import ACT_ON_ARRIVAL, OrderQueue
from clhero_core.robot_geometry import ALL_LEGS, as_leg_list, leg_index
from clhero_core.ros.messages import command_request
from clhero_core.ros.parameters import declare_parameter
from clhero_core.ros.qos import LATCHED_QOS, ORDER_HISTORY_QOS, ORDER_QOS
from clhero_core.ros.services import call_async_with_event, wait_for_response
from clhero_core.ros.spinning import THREAD_JOIN_TIMEOUT_S, spin_nodes, steady_clock
from clhero_core.ros.topics import (GAIT_MANAGER_STATUS, LEGS_STATE_COM, LEG_COMMAND_REQUEST, PATTERN_COMMAND,
    PATTERN_STATE)
from clhero_msgs.msg import GaitManagerStatus, PatternCommand, PatternState
from clhero_msgs.srv import LegCommandRequest, RegisterGaitPattern

from .fsm import PatternStatus, StateFunction, StateMachine
from .leg_state_cache import LegStateCache, LegStateSnapshot, LegStateUnavailable
from .pattern_arg_messages import constraint_to_message, spec_to_declaration
from .pattern_args import ArgConstraint, ArgError, ArgSet, ArgSpec
from .pattern_registration import PatternRegistration
from .response_codes import CommandAnswer, Order

__all__ = ["ClheroRobot", "LegStateCache", "LegStateSnapshot", "LegStateUnavailable"]

#: Polling step of sim-time loop pacing [s of wall time].
SIM_TIME_POLL_S = 0.001


class ClheroRobot:
    """One gait pattern: node, registration, orders, leg state, commands and FSM."""

    def __init__(self, pattern_name: str, args: Sequence[ArgSpec] = (), constraints: Sequence[ArgConstraint] = (),
                 node_name: Optional[str] = None,
                 context: Optional[rclpy.context.Context] = None,
                 leg_state_cache: Optional[LegStateCache] = None, **node_kwargs: Any) -> None:
        self.pattern_name = pattern_name
        self.node = Node(node_name or pattern_name, context=context, **node_kwargs)
        self._args = ArgSet.from_specs(args, constraints)
        self._args_lock = threading.Lock()
        self._state_timeout = declare_parameter(
            self.node, "leg_state_timeout_s", 10.0, "How long leg-state getters wait for a first state [s]",
            0.0, 600.0)
        self._command_answer_timeout = declare_parameter(
            self.node, "command_answer_timeout_s", 1.0, "How long send_commands waits for the command interface [s]",
            0.01, 60.0)
        heartbeat_rate = declare_parameter(
            self.node, "heartbeat_rate_hz", 10.0, "Rate of the pattern_state heartbeat [Hz]", 1.0, 1000.0)
        self._retry_period = declare_parameter(
            self.node, "registration_retry_period_s", 0.5, "Pause between registration attempts [s]", 0.01, 60.0)
        lockstep = declare_parameter(
            self.node, "lockstep", False, "Lockstep simulation: the pattern runs on the ticks and acknowledges "
            "them (docs/simulation.md)")
        gait_params_file = declare_parameter(
            self.node, "gait_params_file", "", "A gait file (best.yaml, clhero_core.gait_params): its args become "
            "this pattern's defaults where it names this pattern; read at start-up ('' = none)")
        if gait_params_file:
            self._use_gait_params(Path(gait_params_file))

        self._engine = StateMachine(sleep=self._sleep, on_change=self._publish_pattern_state,
                                    on_error=self._on_state_error, on_idle=self._on_idle)
        self._orders = OrderQueue()  # lockstep: orders waiting for the tick they act at
        self._orders_received = 0
        self._state_sequence = -1  # of the latest pattern_state published (PatternState.sequence)
        self._state_lock = threading.Lock()
        self._buffered = False
        self._buffer = LegCommandSet()
        self._sent = LegCommandSet()  # what the legs were last told by this pattern (for continue)
        self._command_lock = threading.RLock()
        self._stopping = threading.Event()
        self._spin_thread_id: Optional[int] = None
        self._threads: list[threading.Thread] = []
        self._order_handlers: dict[str, Callable[[str], None]] = {
            Order.START: self._order_start, Order.STOP: self._order_stop, Order.PAUSE: self._order_pause,
            Order.CONTINUE: self._order_continue, Order.FORCE_STATE: self._order_force_state,
            Order.UPDATE_ARGS: self._order_update_args}

        self._command_client = self.node.create_client(LegCommandRequest, LEG_COMMAND_REQUEST)
        self._state_pub = self.node.create_publisher(PatternState, PATTERN_STATE, ORDER_QOS)
        # The interface keeps its last orders for late joiners: a subscription matched after an order
        # went out still gets it (the order id tells the stale ones: _take_order).
        self._order_sub = self.node.create_subscription(PatternCommand, PATTERN_COMMAND, self._on_order,
                                                        ORDER_HISTORY_QOS)
        self._order_lock = threading.Lock()
        self._stale_order_id: Optional[int] = None  # orders of this name up to it predate the registration
        #: This node's life, in its registration: a request sent again is the same registration.
        self._instance_id = uuid.uuid4().hex
        self._early_orders: list[PatternCommand] = []  # of this name, before the registration was answered
        self.leg_state_cache = leg_state_cache or LegStateCache(self.node, lockstep=lockstep)
        self._ticks = self.leg_state_cache.ticks
        if self._ticks is not None:
            self._ticks.add_member(pattern_name, self._on_tick, self._engine.quiescent, self._orders_taken,
                                   lambda: self._state_sequence + 1)
        self._registration = PatternRegistration(self.node, pattern_name, self._registration_request, self._order_sub,
                                                 self._retry_period, self._stopping, self._on_registered)
        self.node.create_subscription(GaitManagerStatus, GAIT_MANAGER_STATUS, self._on_manager_status,
                                      LATCHED_QOS)
        self.node.create_timer(1.0 / heartbeat_rate, self._on_heartbeat_timer,
                               clock=steady_clock())

    def _use_gait_params(self, path: Path) -> None:
        """The gait file's args as this pattern's defaults (registered, and started from); a file
        for another pattern is left alone (every pattern of a process is given it). A bad file or
        args it refuses stop the start-up with the reason."""
        params = load_gait_params(path)
        if params.pattern != self.pattern_name:
            return
        try:
            self._args = self._args.with_defaults(params.args_text())
        except ArgError as error:
            raise ValueError(f"{path}: {error.message}") from None
        self.node.get_logger().info(f"default args from {path}: {self._args.format()}")

    # ================================================================= FSM API
    def attach_state(self, state_id: int, function: StateFunction, initial: bool = False) -> None:
        """Add a state function (taking this robot); exactly one state is the initial one."""
        self._engine.attach_state(state_id, function, initial)

    def transition(self, state_id: int) -> bool:
        """Go to another state; refused (False) while paused or stopped, or for an unknown id."""
        return self._engine.transition(state_id)

    def active_state(self) -> int:
        return self._engine.active_state()

    def status(self) -> PatternStatus:
        return self._engine.status

    def is_paused(self) -> bool:
        return self._engine.is_paused()

    def now_s(self) -> float:
        """The pattern's time [s]: the latest tick in a lockstep simulation, else the node clock
        (sim time in simulation); what state timeouts are measured on."""
        if self._ticks is not None:
            return self._ticks.now_ns * 1e-9
        return self.node.get_clock().now().nanoseconds * 1e-9

    def state_loop(self, rate_hz: float = 100.0) -> Iterator[int]:
        """Iterate at rate_hz (node clock: sim time in simulation) while the calling state is active."""
        return self._engine.state_loop(1.0 / rate_hz)

    # ================================================================= args
    def arg(self, name: str) -> Any:
        """Current value of a declared argument."""
        with self._args_lock:
            return self._args.values[name]

    def has_arg(self, name: str) -> bool:
        """True when the pattern declared an argument of that name (gait code shared by patterns)."""
        with self._args_lock:
            return name in self._args.values

    def get_args(self) -> dict[str, Any]:
        with self._args_lock:
            return dict(self._args.values)

    # ================================================================= leg state
    def leg_state(self, timeout: Optional[float] = None) -> LegStateSnapshot:
        """The latest leg state; waits for the first one, raises LegStateUnavailable if none comes."""
        wait = self._state_timeout if timeout is None else timeout
        snapshot = self.leg_state_cache.latest(wait)
        if snapshot is None:
            raise LegStateUnavailable(f"{self.pattern_name}: no {LEGS_STATE_COM} received within {wait:g} s")
        return snapshot

    def leg_positions(self) -> tuple[float, ...]:
        """Leg angles [rad] in [0, 2*pi), index = leg - 1."""
        return self.leg_state().positions

    def leg_velocities(self) -> tuple[float, ...]:
        """Leg velocities [rad/s], index = leg - 1."""
        return self.leg_state().velocities

    def leg_efforts(self) -> tuple[float, ...]:
        """Leg torques [N m], index = leg - 1."""
        return self.leg_state().efforts

    def legs_at(self, target: float | Sequence[float], tolerance: float,
                legs: int | Iterable[int] = ALL_LEGS) -> bool:
        """True when every listed leg is within tolerance of its target (wrap-aware)."""
        leg_list = as_leg_list(legs)
        positions = self.leg_positions()
        targets = [target] * len(leg_list) if isinstance(target, (int, float)) else list(target)
        return all_near([positions[leg_index(leg)] for leg in leg_list], targets, tolerance)

    # ================================================================= commands
    def buffer_commands(self, enabled: bool) -> None:
        """True: set_* calls accumulate until send_commands; False (default): each is sent at once."""
        self._buffered = bool(enabled)

    def pending_commands(self) -> LegCommandSet:
        """A copy of the commands not yet sent (new_command marks the legs they command)."""
        with self._command_lock:
            return self._buffer.copy()

    def clear_commands(self) -> None:
        """Drop the commands not yet sent."""
        with self._command_lock:
            self._buffer = LegCommandSet()

    def set_leg_position(self, legs: int | Iterable[int], position: float, velocity: float = DEFAULT_VELOCITY,
                         acceleration: float = DEFAULT_ACCELERATION, deceleration: Optional[float] = None,
                         new_acel_profile: bool = True) -> bool:
        """Send legs to `position` [rad]; the sign of `velocity` [rad/s] is the turning sense."""
        return self._set(legs, True, wrap_to_2pi(position), velocity, acceleration, deceleration, new_acel_profile)

    def set_leg_velocity(self, legs: int | Iterable[int], velocity: float,
                         acceleration: float = DEFAULT_ACCELERATION, deceleration: Optional[float] = None,
                         new_acel_profile: bool = True) -> bool:
        """Turn legs at `velocity` [rad/s] (positive = walking-forward sense)."""
        return self._set(legs, False, 0.0, velocity, acceleration, deceleration, new_acel_profile)

    def send_commands(self) -> bool:
        """Send the buffered commands; True when the command interface accepted them.

        A refused request stays in the buffer (the original dropped it). While paused the
        commands are kept and go out with the held ones at continue (returns True).
        """
        if self._spin_thread_id == threading.get_ident():
            raise RuntimeError("send_commands blocks: call it from a state function, not from a ROS callback")
        with self._command_lock:
            if self._buffer.is_empty:
                return False
            if self._engine.status == PatternStatus.PAUSED:
                self._sent.merge(self._buffer)
                self._buffer = LegCommandSet()
                return True
            command = self._buffer.copy()
            # Dispatched under the lock: a pause's hold command is always sent after it, never before.
            future, done = call_async_with_event(self._command_client,
                                                    command_request(command, self.pattern_name))
        response = wait_for_response(self._command_client, future, done, self._command_answer_timeout)
        if response is None:
            self.node.get_logger().warning(f"{LEG_COMMAND_REQUEST}: no answer within {self._command_answer_timeout:g} s",
                                           throttle_duration_sec=2.0)
            return False
        if response.ans != CommandAnswer.ACCEPTED:
            self.node.get_logger().warning(f"command refused ({response.ans}): {response.message}",
                                           throttle_duration_sec=2.0)
            return False
        with self._command_lock:
            self._sent.merge(command)
            self._buffer.discard_sent(command)  # commands set meanwhile stay pending
        return True

    def _set(self, legs: int | Iterable[int], position_command: bool, position: float, velocity: float,
             acceleration: float, deceleration: Optional[float], new_acel_profile: bool) -> bool:
        values = (position, velocity, acceleration, acceleration if deceleration is None else deceleration)
        if not all(math.isfinite(value) for value in values):
            raise ValueError(f"leg command values must be finite, got {values}")
        with self._command_lock:
            for leg in as_leg_list(legs):
                self._buffer.set_leg(leg_index(leg), position_command=position_command, pos=position,
                                     vel=velocity, acel=values[2], decel=values[3],
                                     new_acel_profile=new_acel_profile)
        return True if self._buffered else self.send_commands()

    def _send_async(self, command: LegCommandSet) -> None:
        """Fire-and-forget request, for order callbacks (which must not block the executor)."""
        if command.is_empty or not self._command_client.service_is_ready():
            return
        if self._ticks is not None:  # its effect belongs to this tick: acknowledged once answered
            self._ticks.acknowledger.request_sent()
        future = self._command_client.call_async(command_request(command, self.pattern_name))

        def report(done_future) -> None:
            result = done_future.result()
            if result is not None and result.ans != CommandAnswer.ACCEPTED:
                self.node.get_logger().warning(f"hold/resume command refused: {result.message}")
            if self._ticks is not None:
                self._ticks.acknowledger.request_answered()

        future.add_done_callback(report)

    # ================================================================= running
    def start(self) -> None:
        """Start the FSM and registration threads without spinning (see run_patterns)."""
        if self._engine.initial_state is None:
            raise RuntimeError(f"{self.pattern_name}: attach an initial state before running")
        if self._threads:
            return
        for target, name in ((lambda: self._engine.run(self), "fsm"), (self._registration.run, "registration")):
            thread = threading.Thread(target=target, name=f"{self.pattern_name}_{name}", daemon=True)
            thread.start()
            self._threads.append(thread)

    def run(self) -> None:
        """Register, run the FSM and spin until shutdown (blocks, like the thesis' run())."""
        run_patterns([self])

    def shutdown(self) -> None:
        self._stopping.set()
        self._engine.shutdown()
        for thread in self._threads:
            thread.join(timeout=THREAD_JOIN_TIMEOUT_S)
        self._threads.clear()

    @property
    def registered(self) -> bool:
        return self._registration.registered.is_set()

    def _registration_request(self) -> RegisterGaitPattern.Request:
        return RegisterGaitPattern.Request(
            pattern_name=self.pattern_name, node_name=self.node.get_fully_qualified_name(),
            instance_id=self._instance_id,
            state_ids=list(self._engine.state_ids),
            args=[spec_to_declaration(spec) for spec in self._args.specs.values()],
            constraints=[constraint_to_message(constraint) for constraint in self._args.constraints])

    # ================================================================= callbacks
    def _on_manager_status(self, message: GaitManagerStatus) -> None:
        self._registration.check_listed(message.registered_patterns)

    def _on_order(self, message: PatternCommand) -> None:
        self._spin_thread_id = threading.get_ident()
        order_id = message.order_id
        if message.pattern_name == self.pattern_name:
            with self._order_lock:
                if self._stale_order_id is None and order_id > 0:  # registration not answered yet
                    self._early_orders.append(message)
                    message = None
            if message is not None:
                self._take_order(message)
        self._orders_received = max(self._orders_received, order_id)  # once held or taken: never before
        if self._ticks is not None:
            self._ticks.acknowledger.maybe_acknowledge()

    def _on_registered(self, last_order_id: Optional[int]) -> None:
        """The interface answered the registration (its last order id then), or no longer lists the
        pattern (None): the orders held meanwhile that are newer go on (registration thread)."""
        with self._order_lock:
            self._stale_order_id = last_order_id
            held = list(self._early_orders)
        for message in held if last_order_id is not None else ():
            self._take_order(message)
        with self._order_lock:  # taken (or dropped): received now; any held since stay held
            del self._early_orders[:len(held)]
        if self._ticks is not None:
            self._ticks.acknowledger.maybe_acknowledge()

    def _orders_taken(self) -> int:
        """Lockstep: the highest order id this pattern has received and taken (queued for its tick,
        done, or dropped). An order of its own held until the registration is answered is not
        taken: the tick it was decided on waits for it, so it acts at the next tick on every run,
        however late the answer (a lost one is asked again)."""
        with self._order_lock:
            held_ids = [message.order_id for message in self._early_orders]
        return min([self._orders_received, *(order_id - 1 for order_id in held_ids)])

    def _take_order(self, message: PatternCommand) -> None:
        """An order of this pattern: one of an earlier registration (the history a joining
        subscription hears) is dropped; one stamped with a tick acts at the next; others at once."""
        stale = self._stale_order_id
        if message.order_id > 0 and stale is not None and message.order_id <= stale:
            return
        ticks = self._ticks
        if ticks is not None and message.act_after_ns != ACT_ON_ARRIVAL and ticks.now_ns <= message.act_after_ns:
            self._orders.put(message.act_after_ns, message)  # acts at the next tick
        else:
            self._handle_order(message)

    def _on_tick(self, stamp_ns: int) -> None:
        """Lockstep: a new tick (executor thread): its orders act first, then the FSM sees it."""
        for message in self._orders.due(stamp_ns):
            self._handle_order(message)
        self._engine.notify()

    def _on_idle(self) -> None:
        if self._ticks is not None:
            self._ticks.acknowledger.maybe_acknowledge()

    def _handle_order(self, message: PatternCommand) -> None:
        handler = self._order_handlers.get(message.order)
        if handler is None:
            self.node.get_logger().error(f"unknown order {message.order!r}")
            return
        if message.order in (Order.START, Order.UPDATE_ARGS) and message.args.strip():
            self._apply_args(message.order, message.args)
        handler(message.args)

    def _apply_args(self, order: str, text: str) -> None:
        try:
            with self._args_lock:
                self._args.update(text)
        except ArgError as error:
            self.node.get_logger().error(f"{order}: arguments refused ({error.message}); keeping the previous ones")

    def _order_start(self, _args: str) -> None:
        with self._command_lock:  # a fresh run drops what the last one left
            self._engine.start()
            self._buffer, self._sent = LegCommandSet(), LegCommandSet()

    def _order_stop(self, _args: str) -> None:
        with self._command_lock:
            self._engine.stop()
            self._buffer, self._sent = LegCommandSet(), LegCommandSet()

    def _order_pause(self, _args: str) -> None:
        with self._command_lock:
            if self._engine.pause():
                self._send_async(LegCommandSet.halt())

    def _order_continue(self, _args: str) -> None:
        with self._command_lock:
            if self._engine.resume():
                self._send_async(self._sent.copy())

    def _order_force_state(self, args: str) -> None:
        try:
            state_id = int(args.strip())
        except ValueError:
            self.node.get_logger().error(f"force_state: {args!r} is not a state id")
            return
        if not self._engine.force_state(state_id):
            self.node.get_logger().error(f"force_state {state_id} refused")

    def _order_update_args(self, _args: str) -> None:
        """The args were applied before the handler (they take effect at the next state entry)."""

    def _on_heartbeat_timer(self) -> None:
        self._spin_thread_id = threading.get_ident()
        self._publish_pattern_state()

    def _publish_pattern_state(self) -> None:
        if not self.node.context.ok():
            return
        with self._state_lock:  # the FSM thread and the heartbeat timer both publish
            self._publish_pattern_state_locked()

    def _publish_pattern_state_locked(self) -> None:
        message = PatternState(pattern_name=self.pattern_name, status=int(self._engine.status),
                               active_state=self._engine.active_state(), sequence=self._state_sequence + 1)
        if self._ticks is not None:  # stamped with the tick it happened in
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(max(0, self._ticks.now_ns),
                                                                            1_000_000_000)
        else:
            message.header.stamp = self.node.get_clock().now().to_msg()
        try:
            self._state_pub.publish(message)
        except Exception as error:  # the node being destroyed at shutdown; anything else is said
            if self.node.context.ok():
                self.node.get_logger().error(f"{PATTERN_STATE} not published: {type(error).__name__}: {error}")
            return
        self._state_sequence += 1

    def _on_state_error(self, state_id: int, error: Exception) -> None:
        self.node.get_logger().error(f"state {state_id} raised {type(error).__name__}: {error}; pattern stopped "
                                     "(state 0)")

    def _sleep(self, engine: StateMachine, seconds: float) -> None:
        """Loop pacing on the node clock (sim time when use_sim_time), woken early by orders.

        On sim time the pacing cannot be finer than /clock ticks (the simulation's clock_rate_hz);
        in a lockstep simulation it is the ticks': the first at or after the period.
        """
        ticks = self._ticks
        if ticks is not None:
            target = ticks.now_ns + int(round(seconds * 1e9))
            engine.wait_for_tick(lambda: ticks.now_ns >= target)
            return
        clock = self.node.get_clock()
        if clock.clock_type != ClockType.ROS_TIME or not clock.ros_time_is_active:
            engine.wait_wall(seconds)
            return
        target = clock.now().nanoseconds + int(seconds * 1e9)
        state = engine.active_state()
        while clock.now().nanoseconds < target and engine.active_state() == state and not engine.is_shut_down:
            engine.wait_wall(min(seconds, SIM_TIME_POLL_S))


def run_patterns(robots: Sequence[ClheroRobot], keep_running: Callable[[], bool] = lambda: True) -> None:
    """Run several patterns in one process and one executor (each stays a separate node)."""
    for robot in robots:
        robot.start()
    try:
        with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):  # the normal ends
            spin_nodes([robot.node for robot in robots], keep_running)
    finally:
        for robot in robots:
            robot.shutdown()
