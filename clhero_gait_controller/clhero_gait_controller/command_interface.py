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

In a lockstep simulation (`lockstep`, docs/simulation.md "Lockstep") it is the barrier: it relays
only the leg states on the tick grid (`state_relay_rate_hz`, equal to the simulation's
`lockstep_rate_hz`), waits until every participant (`lockstep_ack`: the pattern processes, and the
`lockstep_participants` named by the bring-up) has acknowledged the tick, and only then publishes
the tick's `legs_command`, stamped with the tick: the simulation steps on. A tick that waits for a
participant that is not a pattern is announced on `lockstep_tick`. A participant not heard for
`lockstep_timeout_s` of wall time is named, dropped and the legs halted. That barrier, not the
heartbeat, watches an active pattern whose process is in it: the physics cannot move on without
that process, and a wall-time halt would come at whatever tick a stalled machine happened to hold.

Single-threaded by design: one executor thread runs every callback, so the command table needs no
lock. Emergency stop: service `emergency_stop` (std_srvs/SetBool, true = engage, false = release);
its state is latched on `emergency_stop_active` (std_msgs/Bool).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Optional

from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from clhero_core.leg_commands import MAX_LEG_ACCELERATION, CommandLimits, LegCommandSet
from clhero_core.lockstep import Acknowledgement, TickBarrier, on_tick_grid, tick_period_ns
from clhero_core.ros.messages import command_message, has_six_legs, header_stamp_ns, set_stamp_ns, stamp_ns
from clhero_core.robot_geometry import MAX_LEG_VELOCITY
from clhero_core.ros.parameters import LiveParameter, declare_parameter
from clhero_core.ros.qos import COMMAND_QOS, LATCHED_QOS, LOCKSTEP_QOS, ORDER_QOS, RELAY_INPUT_QOS, STATE_QOS
from clhero_core.ros.spinning import actuator_clock, run_node_main, steady_clock
from clhero_core.ros.topics import (CHANGE_GAIT_PATTERN, EMERGENCY_STOP, EMERGENCY_STOP_ACTIVE, LEGS_COMMAND,
    LEGS_STATE, LEGS_STATE_COM, LEG_COMMAND_REQUEST, LOCKSTEP_ACK, LOCKSTEP_TICK, PATTERN_STATE)
from clhero_msgs.msg import LegCommand, LegState, LockstepAck, LockstepTick, PatternState
from clhero_msgs.srv import ChangeGaitPattern, LegCommandRequest

from .command_gate import CommandGate, Published, RelayRateLimiter
from .gait_manager import PATTERN_NAME_PATTERN
from .response_codes import ChangeAnswer

#: How often the lockstep barrier looks for overdue participants [Hz of wall time].
LOCKSTEP_CHECK_RATE_HZ = 10.0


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
                                    "Legs halt when the active pattern is silent this long [s]", 0.05, 10.0,
                                    live=LiveParameter(self._set_pattern_timeout))
        watchdog_rate = declare_parameter(self, "watchdog_rate_hz", 50.0,
                                          "Rate of the silent-pattern check [Hz]; the halt comes at most "
                                          "one period after pattern_timeout_s", 20.0, 1000.0)
        limits = CommandLimits(
            max_velocity=declare_parameter(self, "max_leg_velocity", MAX_LEG_VELOCITY,
                                           "Largest |velocity| accepted [rad/s]; lowered below the latched "
                                           "command's, the legs halt", 0.0, 1000.0,
                                           live=LiveParameter(lambda value: self._set_limit(max_velocity=value))),
            max_acceleration=declare_parameter(self, "max_leg_acceleration", MAX_LEG_ACCELERATION,
                                               "Largest acceleration/deceleration accepted [rad/s^2]; lowered "
                                               "below the latched command's, the legs halt", 0.0, 1.0e6,
                                               live=LiveParameter(
                                                   lambda value: self._set_limit(max_acceleration=value))),
        )
        self._lockstep = declare_parameter(self, "lockstep", False,
                                           "Lockstep simulation: hold each tick until every participant has "
                                           "acknowledged it (docs/simulation.md)")
        participants = declare_parameter(self, "lockstep_participants", [""],
                                         "Participants waited for from the first tick on (a script driving the "
                                         "simulation), besides those that join by acknowledging")
        lockstep_timeout = declare_parameter(self, "lockstep_timeout_s", 5.0,
                                             "A participant a tick has waited for this long [s of wall time] is "
                                             "dropped and the legs halted", 0.1, 600.0)
        join_timeout = declare_parameter(self, "lockstep_join_timeout_s", 120.0,
                                         "How long an expected participant may take to join [s of wall time]",
                                         1.0, 3600.0)
        self._gate = CommandGate(limits, timeout)
        self._relay_limiter = RelayRateLimiter(relay_rate)
        self._tick_period_ns = tick_period_ns(relay_rate)
        self._barrier = TickBarrier([name for name in participants if name], lockstep_timeout, join_timeout)
        self._tick_table: Optional[Published] = None  # lockstep: what the next tick's answer carries
        self._tick_message: Optional[LegCommand] = None  # and its message, refilled only when it changes

        self._command_pub = self.create_publisher(LegCommand, LEGS_COMMAND, COMMAND_QOS)
        self._state_pub = self.create_publisher(LegState, LEGS_STATE_COM, STATE_QOS)
        self._estop_pub = self.create_publisher(Bool, EMERGENCY_STOP_ACTIVE, LATCHED_QOS)
        self.create_subscription(LegState, LEGS_STATE, self._on_legs_state, RELAY_INPUT_QOS, raw=True)
        self.create_subscription(PatternState, PATTERN_STATE, self._on_pattern_state, ORDER_QOS)
        self.create_service(ChangeGaitPattern, CHANGE_GAIT_PATTERN, self._on_change_gait_pattern)
        self.create_service(LegCommandRequest, LEG_COMMAND_REQUEST, self._on_leg_command_request)
        self.create_service(SetBool, EMERGENCY_STOP, self._on_emergency_stop)
        if self._lockstep:  # every tick is answered: no keep-alive re-send
            self.create_subscription(LockstepAck, LOCKSTEP_ACK, self._on_lockstep_ack, LOCKSTEP_QOS)
            self._tick_pub = self.create_publisher(LockstepTick, LOCKSTEP_TICK, LOCKSTEP_QOS)
            self.create_timer(1.0 / LOCKSTEP_CHECK_RATE_HZ, self._check_lockstep, clock=steady_clock())
        elif resend_rate > 0.0:
            self.create_timer(1.0 / resend_rate, self._resend, clock=actuator_clock(self))
        self.create_timer(1.0 / watchdog_rate, self._check_silence, clock=steady_clock())
        self._estop_pub.publish(Bool(data=False))
        self._publish(self._gate.set_active(""))
        if self._lockstep:
            self.get_logger().info(f"command interface up, lockstep: ticks every {self._tick_period_ns * 1e-6:g} ms "
                                   f"of sim time, pattern timeout {timeout:g} s")
        else:
            self.get_logger().info(f"command interface up: relay <= {relay_rate:g} Hz, re-send {resend_rate:g} Hz, "
                                   f"pattern timeout {timeout:g} s")

    # ----------------------------------------------------------------- parameters at run time
    def _set_pattern_timeout(self, timeout_s: float) -> None:
        self._gate.set_pattern_timeout(timeout_s)
        self.get_logger().info(f"pattern_timeout_s set to {timeout_s:g} s")

    def _set_limit(self, **limit: float) -> None:
        halted = self._gate.set_limits(dataclasses.replace(self._gate.limits, **limit))
        name, value = next(iter(limit.items()))
        if halted is None:
            self.get_logger().info(f"{name} set to {value:g}")
            return
        self.get_logger().warning(f"{name} set to {value:g}: the latched command exceeds it, every leg halted")
        self._publish(halted)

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
        if self._lockstep:
            self._on_lockstep_state(raw)
            return
        # Slots on the states' own stamps (the actuator's clock, exact whatever the /clock rate);
        # the node clock for unstamped states.
        now_ns = header_stamp_ns(raw) or self.get_clock().now().nanoseconds
        if not self._relay_limiter.due(now_ns) or not self._six_legs(raw):
            return
        self._relay_limiter.relayed(now_ns)
        self._state_pub.publish(raw)

    def _six_legs(self, raw: bytes) -> bool:
        """A relayed state must hold six legs: one that does not is dropped with a warning."""
        message = deserialize_message(raw, LegState)
        if has_six_legs(message):
            return True
        self.get_logger().warning(f"dropping a legs_state with array sizes {len(message.pos)}/"
                                  f"{len(message.vel)}/{len(message.torq)} (6 expected)", throttle_duration_sec=5.0)
        return False

    # ----------------------------------------------------------------- lockstep
    def _on_lockstep_state(self, raw: bytes) -> None:
        """A leg state in lockstep: a tick (on the grid) is relayed and held until acknowledged."""
        stamp_ns = header_stamp_ns(raw)
        if stamp_ns is None or not on_tick_grid(stamp_ns, self._tick_period_ns) or not self._six_legs(raw):
            return
        repeated = stamp_ns == self._barrier.pending_ns
        self._state_pub.publish(raw)
        if self._barrier.tick(stamp_ns, time.monotonic()):
            self._answer_tick(self._barrier.completed_ns)
        elif self._barrier.waits_for_others() or repeated:
            self._announce_tick()

    def _on_lockstep_ack(self, message: LockstepAck) -> None:
        stamp = message.header.stamp
        ack = Acknowledgement(message.participant, stamp_ns(stamp),
                              message.pattern_process, message.order_id, message.lease_until_ns, message.leaving,
                              tuple(zip(message.patterns, message.states_published)))
        if not ack.participant:
            return
        joined = ack.participant not in self._barrier.participants and not ack.leaving
        if joined:
            self.get_logger().info(f"lockstep: {ack.participant} joined at tick {ack.tick_ns * 1e-9:.3f} s")
        if self._barrier.acknowledge(ack, time.monotonic()):
            self._answer_tick(self._barrier.completed_ns)
        elif joined and self._barrier.waits_for_others():
            self._announce_tick()  # those who wait for the stack to be complete hear of it

    def _check_lockstep(self) -> None:
        now = time.monotonic()
        late = self._barrier.overdue(now)
        if not late:
            if self._barrier.announcement_due(now):  # the simulation waits on: it hears that we live
                self._announce_tick()
            return
        tick = self._barrier.pending_ns
        fault = (f"lockstep: {', '.join(late)} did not acknowledge tick {tick * 1e-9:.3f} s (or did not receive "
                 f"the order it awaits) within {self._barrier.timeout_s:g} s of wall time: dropped from the "
                 "barrier, every leg halted")
        self.get_logger().error(fault)
        self._publish(self._gate.halt())
        completed = self._barrier.drop(late)
        self._announce_tick(fault, tick)
        if completed:
            self._answer_tick(self._barrier.completed_ns)

    def _announce_tick(self, fault: str = "", tick_ns: Optional[int] = None) -> None:
        """LockstepTick: the waiting tick, for the participants that decide on it."""
        barrier = self._barrier
        stamp_ns = barrier.pending_ns if tick_ns is None else tick_ns
        sequences = barrier.states_published()
        message = LockstepTick(waiting_for=barrier.waiting_for(), participants=sorted(barrier.participants),
                               patterns=list(sequences), states_published=list(sequences.values()),
                               order_id=barrier.received_order_id(), fault=fault)
        set_stamp_ns(message.header.stamp, stamp_ns or 0)
        self._tick_pub.publish(message)
        barrier.announced(time.monotonic())

    def _answer_tick(self, stamp_ns: int) -> None:
        """The tick's legs_command, stamped with the tick: the simulation steps on."""
        if self._tick_message is None or self._tick_table is not None:
            table = self._tick_table or self._gate.repeat()
            self._tick_message = command_message(table.table, table.source_pattern, self.get_clock().now().to_msg())
            self._tick_table = None
        message = self._tick_message
        set_stamp_ns(message.header.stamp, stamp_ns)
        self._command_pub.publish(message)
        # The next tick re-sends the table without its one-shot profile flags.
        message.new_acel_profile = [False] * len(message.new_acel_profile)

    def _resend(self) -> None:
        self._publish(self._gate.repeat())

    def _check_silence(self) -> None:
        if self._lockstep and self._barrier.runs_pattern(self._gate.active_pattern):
            # no tick completes without its process, which the barrier drops (and halts) when silent
            self._gate.heard_from(self._gate.active_pattern)
            return
        published = self._gate.check_silence()
        if published is not None:
            self.get_logger().warning(f"active pattern {self._gate.active_pattern} silent for more than "
                                      f"{self._gate.pattern_timeout:g} s: legs halted")
            self._publish(published)

    def _publish(self, published: Published) -> None:
        if self._lockstep:  # sent with the tick's answer
            self._tick_table = published
            return
        self._command_pub.publish(command_message(published.table, published.source_pattern,
                                                            self.get_clock().now().to_msg()))


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(CommandInterfaceNode, args)


if __name__ == "__main__":
    main()
