"""The Gait Pattern Interface's core: the registry of gait patterns and the one active pattern.

Plain Python. The node shell gives it two actions: `set_active_at_command_interface(name, done)`
(the change_gait_pattern call, asynchronous: done(ok, message) when the command interface answered
or the call timed out, possibly before it returns) and `send_order(name, order, args)` (the
pattern_command broadcast). An order that waits for the command interface is answered through
its `on_answer` when that answer comes, so the node's timers never wait for it; a change of the
active pattern made meanwhile (the operator lost, the pattern vanished) supersedes a start still
waiting, which then starts nothing. Fixes of the original: stop clears the active pattern and halts the
legs; start is a transaction (the command interface switches first; a refusal changes nothing)
and stops the previous pattern before the new one starts; update_args and force_state
are validated; duplicate and empty names are refused; vanished patterns are unregistered; and
a walk ordered by an operator on another machine stops when that operator falls silent
(operator_watch.py).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Optional

from .fsm import IDLE_STATE, PatternStatus
from .operator_watch import OperatorWatch
from .pattern_args import ArgConstraint, ArgError, ArgSet, ArgSpec
from .response_codes import ControlAnswer, Order, RegisterAnswer

PATTERN_NAME_PATTERN = re.compile(r"^[A-Za-z0-9_]{1,64}$")
#: Orders that move the robot: only an operator the robot hears may give them (stop and pause
#: are always obeyed).
MOVING_ORDERS = (Order.START, Order.CONTINUE, Order.UPDATE_ARGS, Order.FORCE_STATE)
#: Orders after which the walk belongs to the operator that gave them.
TYING_ORDERS = (Order.START, Order.CONTINUE)
#: The default silence of a walk's operator that stops the walk [s].
DEFAULT_OPERATOR_TIMEOUT_S = 1.0


@dataclass
class RegisteredPattern:
    """A registered pattern as the manager knows it."""

    name: str
    node_name: str
    state_ids: tuple[int, ...]
    args: ArgSet
    reported_status: PatternStatus = PatternStatus.STOPPED
    reported_state: int = -1
    last_heard: float = 0.0
    #: The registering node's life (RegisterGaitPattern.instance_id; "" = not given).
    instance_id: str = ""
    #: What the interface answered this registration with (its last order id then).
    answered_order_id: int = 0


@dataclass
class Answer:
    code: ControlAnswer | RegisterAnswer
    message: str

    @property
    def ok(self) -> bool:
        return self.code == 0


@dataclass
class ManagerSnapshot:
    """What the status topic shows."""

    patterns: list[RegisteredPattern]
    active_pattern: str
    active_state: int
    paused: bool
    last_transition_time: float
    last_event: str
    walk_operator: str


#: The command interface's answer to a change of the active pattern: (accepted, its message).
SwitchDone = Callable[[bool, str], None]
#: Where an order's answer goes (at once, or once the command interface answered).
AnswerSink = Callable[[Answer], None]


def _ignore_answer(answer: Answer) -> None:
    """The sink of an order whose caller reads handle()'s return value only."""


@dataclass
class GaitManager:
    """Registry and arbitration of the gait patterns (one active at a time)."""

    set_active_at_command_interface: Callable[[str, SwitchDone], None]
    send_order: Callable[[str, str, str], None]
    #: Wall clock: the status' transition times only (liveness is timed on `monotonic`).
    clock: Callable[[], float] = time.time
    patterns: dict[str, RegisteredPattern] = field(default_factory=dict)
    active_pattern: str = ""
    paused: bool = False
    last_transition_time: float = 0.0
    last_event: str = "started"
    #: Operator heartbeats, timed on the monotonic clock (never the wall clock, which may jump).
    operators: OperatorWatch = field(default_factory=lambda: OperatorWatch(DEFAULT_OPERATOR_TIMEOUT_S))
    monotonic: Callable[[], float] = time.monotonic
    #: Counts the changes of the active pattern asked of the command interface: a start whose
    #: answer comes after a later change is superseded.
    _switches: int = 0

    # ----------------------------------------------------------------- registry
    def register(self, name: str, node_name: str, state_ids: Iterable[int],
                 arg_specs: Iterable[ArgSpec], constraints: Iterable[ArgConstraint] = (), instance_id: str = "",
                 last_order_id: int = 0) -> Answer:
        """Register a pattern; the same node registering again refreshes its declaration (it was
        restarted), unless it is the same life of the node asking again (instance_id: its answer
        was lost), which changes nothing. last_order_id: the interface's last order now, which
        the registration is answered with (registered_order_id says it for a repeated one)."""
        if not PATTERN_NAME_PATTERN.match(name or ""):
            return Answer(RegisterAnswer.INVALID_NAME,
                          f"pattern name {name!r} must be 1-64 characters of [A-Za-z0-9_]")
        existing = self.patterns.get(name)
        if existing is not None and existing.node_name != node_name:
            return Answer(RegisterAnswer.DUPLICATE_NAME,
                          f"{name!r} is already registered by {existing.node_name}")
        if existing is not None and instance_id and existing.instance_id == instance_id:
            existing.last_heard = self.monotonic()
            return Answer(RegisterAnswer.SUCCESS, f"{name} registered (asked again)")
        ids = tuple(sorted(set(int(state_id) for state_id in state_ids)))
        if any(state_id <= IDLE_STATE for state_id in ids):
            return Answer(RegisterAnswer.INVALID_DECLARATION, "state ids must be positive (0 is the idle state)")
        try:
            arg_set = ArgSet.from_specs(arg_specs, constraints)
        except ValueError as error:
            return Answer(RegisterAnswer.INVALID_DECLARATION, str(error))
        if existing is not None:
            arg_set.apply({key: value for key, value in existing.args.values.items() if key in arg_set.specs})
        self.patterns[name] = RegisteredPattern(name, node_name, ids, arg_set, last_heard=self.monotonic(),
                                                instance_id=instance_id, answered_order_id=last_order_id)
        verb = "re-registered" if existing else "registered"
        if existing is not None and name == self.active_pattern:
            # A pattern registers again only after a restart: its FSM is idle, whatever ran is gone.
            self._deactivate_saying(f"active pattern {name} re-registered (restarted)")
        else:
            self._event(f"{name} {verb} by {node_name}")
        return Answer(RegisterAnswer.SUCCESS, f"{name} {verb}")

    def registered_order_id(self, name: str) -> int:
        """The last order id a pattern's registration was answered with (0: not registered)."""
        pattern = self.patterns.get(name)
        return pattern.answered_order_id if pattern is not None else 0

    def unregister(self, name: str, reason: str) -> None:
        """Remove a pattern; if it was active, halt the legs."""
        if name not in self.patterns:
            return
        del self.patterns[name]
        if name == self.active_pattern:
            self._deactivate_saying(f"active pattern {name} unregistered ({reason})")
        else:
            self._event(f"{name} unregistered ({reason})")

    def prune(self, live_node_names: set[str], liveness_timeout: float) -> list[str]:
        """Unregister patterns whose node left the graph and stopped its heartbeat (monotonic time)."""
        now = self.monotonic()
        gone = [p.name for p in self.patterns.values()
                if p.node_name not in live_node_names and now - p.last_heard > liveness_timeout]
        for name in gone:
            node_name = self.patterns[name].node_name
            self.unregister(name, f"node {node_name} disappeared")
        return gone

    def pattern_reported(self, name: str, status: PatternStatus, state: int) -> bool:
        """A heartbeat from a pattern; return True when the status shown changed."""
        pattern = self.patterns.get(name)
        if pattern is None:
            return False
        pattern.last_heard = self.monotonic()
        changed = (pattern.reported_status, pattern.reported_state) != (status, state)
        pattern.reported_status, pattern.reported_state = status, state
        if changed and name == self.active_pattern:
            self.last_transition_time = self.clock()
            return True
        return False

    # ----------------------------------------------------------------- orders
    def handle(self, pattern_name: str, order: str, args: str, operator_id: str = "",
               on_answer: AnswerSink = _ignore_answer) -> Optional[Answer]:
        """One gait_pattern_control request (from `operator_id`, "" = the robot itself). A refused
        order changes nothing. The answer goes to on_answer, and is returned when it is known by
        the time this returns (None: it comes once the command interface answered)."""
        answered: list[Answer] = []

        def deliver(answer: Answer) -> None:
            if answer.ok and order in TYING_ORDERS:
                self.operators.tie(operator_id)
            answered.append(answer)
            on_answer(answer)

        if order not in Order.ALL:
            deliver(Answer(ControlAnswer.UNKNOWN_ORDER, f"unknown order {order!r}; orders: {', '.join(Order.ALL)}"))
        elif order in MOVING_ORDERS and not self.operators.is_heard(operator_id, self.monotonic()):
            deliver(Answer(ControlAnswer.OPERATOR_NOT_HEARD,
                           f"{order} refused: no operator_heartbeat of {operator_id!r} within "
                           f"{self.operators.timeout_s:g} s (is its link up?); nothing changed"))
        else:
            self._handle(pattern_name, order, args, deliver)
        return answered[0] if answered else None

    def operator_heard(self, operator_id: str) -> None:
        """An operator_heartbeat arrived."""
        self.operators.heard(operator_id, self.monotonic())

    def check_operator(self) -> bool:
        """Stop the active walk if its operator has gone silent; True when it did (the status changed)."""
        now = self.monotonic()
        lost = self.operators.lost(now)
        if lost is None:
            return False
        silence = self.operators.silence(lost, now)
        name = self.active_pattern
        self.operators.release()
        if not name:
            return False
        self.send_order(name, Order.STOP, "")
        heard = "never heard" if silence == float("inf") else f"not heard for {silence:.1f} s"
        stopped = (f"operator {lost} {heard} (operator_timeout_s {self.operators.timeout_s:g}): {name} stopped; "
                   "nothing moves until an order comes")
        self._deactivate_saying(stopped)
        return True

    def _handle(self, pattern_name: str, order: str, args: str, deliver: AnswerSink) -> None:
        pattern = self.patterns.get(pattern_name)
        if pattern is None:
            deliver(Answer(ControlAnswer.NOT_REGISTERED, f"no pattern {pattern_name!r} is registered"
                                                         f" (registered: {', '.join(self.patterns) or 'none'})"))
        elif order == Order.START:
            self._start(pattern, args, deliver)
        elif order == Order.UPDATE_ARGS:
            deliver(self._update_args(pattern, args))
        elif pattern_name != self.active_pattern:
            deliver(Answer(ControlAnswer.NOT_ACTIVE_PATTERN,
                           f"{pattern_name} is not the active pattern (active: {self.active_pattern or 'none'})"))
        elif order == Order.STOP:
            self._stop(pattern, deliver)
        elif order == Order.PAUSE:
            deliver(self._pause(pattern_name))
        elif order == Order.CONTINUE:
            deliver(self._continue(pattern_name))
        else:
            deliver(self._force_state(pattern, args))

    def _pause(self, pattern_name: str) -> Answer:
        if self.paused:
            return Answer(ControlAnswer.INVALID_IN_CURRENT_STATE, f"{pattern_name} is already paused")
        self.send_order(pattern_name, Order.PAUSE, "")
        self.paused = True
        self._event(f"{pattern_name} paused")
        return Answer(ControlAnswer.SUCCESS, f"{pattern_name} paused")

    def _continue(self, pattern_name: str) -> Answer:
        if not self.paused:
            return Answer(ControlAnswer.INVALID_IN_CURRENT_STATE,
                          f"{pattern_name} is not paused (continue is only valid after pause)")
        self.send_order(pattern_name, Order.CONTINUE, "")
        self.paused = False
        self._event(f"{pattern_name} continued")
        return Answer(ControlAnswer.SUCCESS, f"{pattern_name} continued")

    def _start(self, pattern: RegisteredPattern, args: str, deliver: AnswerSink) -> None:
        """Start as a transaction (like ros2_control's strict switch): the command interface is
        switched first, which halts the legs and gates the previous pattern out; only once it has
        confirmed is the previous FSM stopped, the args applied and the new FSM started. If it
        refuses or does not answer, or the active pattern changed while it was asked (the
        operator lost, the pattern vanished), nothing has changed: the previous pattern stays
        active (or none does)."""
        try:
            values = pattern.args.validate(args)
        except ArgError as error:
            deliver(Answer(error.code, error.message))
            return
        switch = self._next_switch()

        def switched(ok: bool, message: str) -> None:
            if not ok:
                deliver(Answer(ControlAnswer.COMMAND_INTERFACE_UNAVAILABLE,
                               f"the command interface did not accept {pattern.name}: {message}; nothing changed"))
                return
            if switch != self._switches or self.patterns.get(pattern.name) is not pattern:
                deliver(Answer(ControlAnswer.COMMAND_INTERFACE_UNAVAILABLE,
                               f"{pattern.name} not started: the active pattern changed while the command interface "
                               f"was asked ({self.last_event}); nothing started"))
                return
            previous = self.active_pattern
            if previous:
                self.send_order(previous, Order.STOP, "")
            pattern.args.apply(values)
            self.active_pattern = pattern.name
            self.paused = False
            pattern.reported_state = -1
            self.send_order(pattern.name, Order.START, pattern.args.format(values) if values else "")
            stopped = f" ({previous} stopped first)" if previous else ""
            self._event(f"{pattern.name} started{stopped}")
            deliver(Answer(ControlAnswer.SUCCESS, f"{pattern.name} started{stopped}"))

        self.set_active_at_command_interface(pattern.name, switched)

    def _stop(self, pattern: RegisteredPattern, deliver: AnswerSink) -> None:
        self.send_order(pattern.name, Order.STOP, "")

        def halted(ok: bool, what: str) -> None:
            self._event(f"{pattern.name} stopped; {what}")
            if ok:
                deliver(Answer(ControlAnswer.SUCCESS, f"{pattern.name} stopped; {what}"))
            else:
                deliver(Answer(ControlAnswer.COMMAND_INTERFACE_UNAVAILABLE, f"{pattern.name} stopped, but {what}"))

        self._deactivate(halted)

    def _update_args(self, pattern: RegisteredPattern, args: str) -> Answer:
        try:
            values = pattern.args.validate(args)
        except ArgError as error:
            return Answer(error.code, error.message)
        if not values:
            return Answer(ControlAnswer.INVALID_ARGS_SYNTAX, "update_args needs at least one 'name: value'")
        pattern.args.apply(values)
        text = pattern.args.format(values)
        self.send_order(pattern.name, Order.UPDATE_ARGS, text)
        self._event(f"{pattern.name} args updated: {text}")
        return Answer(ControlAnswer.SUCCESS, f"{pattern.name} args updated: {text}")

    def _force_state(self, pattern: RegisteredPattern, args: str) -> Answer:
        text = args.strip()
        try:
            state_id = int(text)
        except ValueError:
            return Answer(ControlAnswer.UNKNOWN_STATE, f"force_state needs a state id in args, got {args!r}")
        if state_id != IDLE_STATE and state_id not in pattern.state_ids:
            known = ", ".join(str(i) for i in (IDLE_STATE, *pattern.state_ids))
            return Answer(ControlAnswer.UNKNOWN_STATE, f"{pattern.name} has no state {state_id} (states: {known})")
        self.send_order(pattern.name, Order.FORCE_STATE, str(state_id))
        self._event(f"{pattern.name} forced to state {state_id}")
        return Answer(ControlAnswer.SUCCESS, f"{pattern.name} forced to state {state_id}")

    # ----------------------------------------------------------------- status
    def snapshot(self) -> ManagerSnapshot:
        active = self.patterns.get(self.active_pattern)
        return ManagerSnapshot(
            patterns=list(self.patterns.values()),
            active_pattern=self.active_pattern,
            active_state=active.reported_state if active else -1,
            paused=self.paused,
            last_transition_time=self.last_transition_time,
            last_event=self.last_event,
            walk_operator=self.operators.walk_operator,
        )

    def _next_switch(self) -> int:
        self._switches += 1
        return self._switches

    def _deactivate(self, then: SwitchDone) -> None:
        """No pattern is active any more (at once): the command interface halts the legs; then(ok,
        what happened) once it answered."""
        self._clear_active()
        self._next_switch()

        def confirmed(ok: bool, message: str) -> None:
            then(ok, "legs halted" if ok else f"the command interface did not confirm the halt: {message}")

        self.set_active_at_command_interface("", confirmed)

    def _deactivate_saying(self, what: str) -> None:
        """_deactivate for an event: said at once, and again with the halt's outcome once known."""
        self._event(what)
        self._deactivate(lambda ok, halted: self._event(f"{what}; {halted}"))

    def _clear_active(self) -> None:
        self.active_pattern = ""
        self.paused = False
        self.operators.release()

    def _event(self, text: str) -> None:
        self.last_event = text
        self.last_transition_time = self.clock()
