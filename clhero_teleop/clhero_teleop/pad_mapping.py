"""Gamepad teleoperation (thesis 9.2) as plain Python: which pattern a pad asks for, and the orders.

A `PadMapping` (from YAML: clhero_teleop/config/pad_rumblepad2.yaml) names pad actions, each a
pattern with args and a trigger: a button, an axis beyond a threshold in one sense (never a
float equality), or a combination of buttons held together (a combination wins over its
member buttons). `PadTeleop.update` turns the latest pad reading and the manager's status into
orders, as the thesis' teleop did but safer:

- pressing an action starts its pattern, or continues it when it is the paused active one;
- releasing it pauses the pattern it started (the legs halt at once);
- nothing happens without the enable (deadman) button, when it is required;
- a pad that falls silent for longer than `timeout_s` counts as released (a pad unplugged while a
  button is held does not walk on), and when it speaks again nothing counts until every action
  and the enable button have been seen released, as a deadman switch re-arms (a link that returns with a button still held, or stuck, orders
  nothing: the next press does); indices beyond a reading's arrays count as not pressed (an
  unplugged pad publishes empty arrays), and so do non-finite axes;
- the active pattern comes from the manager's status, never from memory.

In stick mode the analog sticks give a velocity (with a dead zone) for the cmd_vel interface
instead, while the enable button is held; zero on release or silence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence

START, CONTINUE, PAUSE = "start", "continue", "pause"


@dataclass(frozen=True)
class Trigger:
    """button: an index; axis with sense (+1 / -1) and threshold; or buttons held together."""

    button: Optional[int] = None
    axis: Optional[int] = None
    sense: float = 1.0
    threshold: float = 0.5
    buttons: tuple[int, ...] = ()

    @staticmethod
    def from_mapping(data: Mapping[str, Any]) -> "Trigger":
        unknown = set(data) - {"button", "axis", "sense", "threshold", "buttons"}
        if unknown:
            raise ValueError(f"unknown trigger keys {sorted(unknown)}")
        trigger = Trigger(button=data.get("button"), axis=data.get("axis"), sense=float(data.get("sense", 1.0)),
                          threshold=float(data.get("threshold", 0.5)), buttons=tuple(data.get("buttons", ())))
        kinds = [trigger.button is not None, trigger.axis is not None, bool(trigger.buttons)]
        if sum(kinds) != 1:
            raise ValueError(f"a trigger needs exactly one of button, axis, buttons: {dict(data)}")
        indices = [index for index in (trigger.button, trigger.axis, *trigger.buttons) if index is not None]
        if any(not isinstance(index, int) or index < 0 for index in indices):
            raise ValueError(f"pad indices are integers from 0: {dict(data)}")
        if trigger.axis is not None and not (0.0 < trigger.threshold <= 1.0 and trigger.sense in (-1.0, 1.0)):
            raise ValueError(f"axis trigger needs sense +-1 and a threshold in (0, 1]: {dict(data)}")
        return trigger

    def held(self, reading: "PadReading") -> bool:
        if self.button is not None:
            return reading.button(self.button)
        if self.axis is not None:
            return self.sense * reading.axis(self.axis) >= self.threshold
        return all(reading.button(index) for index in self.buttons)

    @property
    def size(self) -> int:
        """How many inputs it needs (a combination outranks a single button)."""
        return len(self.buttons) or 1


@dataclass(frozen=True)
class PadAction:
    name: str
    pattern: str
    args: str
    trigger: Trigger


@dataclass(frozen=True)
class StickSettings:
    linear_axis: int = 1
    angular_axis: int = 3
    max_linear: float = 0.15  # [m/s] at full deflection
    max_angular: float = 0.5  # [rad/s]
    dead_zone: float = 0.15


@dataclass(frozen=True)
class PadMapping:
    actions: tuple[PadAction, ...]
    enable_button: Optional[int] = None  # None: no deadman
    sticks: StickSettings = field(default_factory=StickSettings)

    @staticmethod
    def from_mapping(data: Mapping[str, Any]) -> "PadMapping":
        actions = []
        for name, entry in (data.get("actions") or {}).items():
            if "pattern" not in entry or "trigger" not in entry:
                raise ValueError(f"action {name}: needs pattern and trigger")
            actions.append(PadAction(name, str(entry["pattern"]), str(entry.get("args", "")),
                                     Trigger.from_mapping(entry["trigger"])))
        if not actions:
            raise ValueError("the pad mapping has no actions")
        sticks = StickSettings(**(data.get("sticks") or {}))
        enable = data.get("enable_button")
        return PadMapping(tuple(actions), None if enable is None or enable < 0 else int(enable), sticks)


@dataclass(frozen=True)
class PadReading:
    """One sensor_msgs/Joy's arrays (any length) and when it arrived [s]."""

    axes: Sequence[float]
    buttons: Sequence[int]
    time: float

    def button(self, index: int) -> bool:
        return 0 <= index < len(self.buttons) and self.buttons[index] == 1

    def axis(self, index: int) -> float:
        if not 0 <= index < len(self.axes):
            return 0.0
        value = self.axes[index]
        return max(-1.0, min(1.0, value)) if math.isfinite(value) else 0.0


@dataclass(frozen=True)
class Order:
    order: str
    pattern: str
    args: str = ""


@dataclass
class PadTeleop:
    mapping: PadMapping
    timeout_s: float = 0.5

    def __post_init__(self) -> None:
        self.held: Optional[PadAction] = None
        self.started: Optional[PadAction] = None  # the action whose pattern this pad started last
        #: The pad fell silent while something was held: nothing counts until it is seen released.
        self.awaiting_release = False
        self._sticks_moving = False

    def _note_silence(self, reading: Optional[PadReading], now: float, was_active: bool) -> None:
        """Silence while something was active arms the release wait; a reading with nothing held clears it."""
        silent = self._silent(reading, now)
        if silent and was_active:
            self.awaiting_release = True
        elif not silent and self.awaiting_release:
            self.awaiting_release = self._anything_held(reading)

    def _silent(self, reading: Optional[PadReading], now: float) -> bool:
        return reading is None or now - reading.time > self.timeout_s

    def held_action(self, reading: Optional[PadReading], now: float) -> Optional[PadAction]:
        """The action the pad asks for now (None: nothing, not enabled, the pad is silent, or it
        has not been seen released since it fell silent)."""
        if self._silent(reading, now) or self.awaiting_release:
            return None
        if self.mapping.enable_button is not None and not reading.button(self.mapping.enable_button):
            return None
        held = [action for action in self.mapping.actions if action.trigger.held(reading)]
        return max(held, key=lambda action: action.trigger.size) if held else None

    def update(self, reading: Optional[PadReading], now: float, active_pattern: str, paused: bool) -> list[Order]:
        """The orders for the latest reading (None: none yet) and the manager's status."""
        self._note_silence(reading, now, self.held is not None)
        wanted = self.held_action(reading, now)
        orders: list[Order] = []
        if wanted is not None and (self.held is None or wanted.name != self.held.name):
            same = self.started is not None and self.started.name == wanted.name
            if active_pattern == wanted.pattern and paused and same:
                orders.append(Order(CONTINUE, wanted.pattern))
            else:
                orders.append(Order(START, wanted.pattern, wanted.args))
            self.started = wanted
        elif wanted is None and self.held is not None:
            if self.started is not None and active_pattern == self.started.pattern and not paused:
                orders.append(Order(PAUSE, self.started.pattern))
        self.held = wanted
        return orders

    def _anything_held(self, reading: PadReading) -> bool:
        return any(action.trigger.held(reading) for action in self.mapping.actions) or (
            self.mapping.enable_button is not None and reading.button(self.mapping.enable_button))

    def stick_velocity(self, reading: Optional[PadReading], now: float) -> tuple[float, float]:
        """(linear [m/s], angular [rad/s]) from the sticks; zero when silent, not enabled, or not
        seen released since it fell silent."""
        self._note_silence(reading, now, self._sticks_moving)
        self._sticks_moving = False
        if self._silent(reading, now) or self.awaiting_release:
            return 0.0, 0.0
        if self.mapping.enable_button is not None and not reading.button(self.mapping.enable_button):
            return 0.0, 0.0
        sticks = self.mapping.sticks

        def scaled(axis: int, limit: float) -> float:
            value = reading.axis(axis)
            if abs(value) <= sticks.dead_zone:
                return 0.0
            return math.copysign((abs(value) - sticks.dead_zone) / (1.0 - sticks.dead_zone), value) * limit

        velocity = scaled(sticks.linear_axis, sticks.max_linear), scaled(sticks.angular_axis, sticks.max_angular)
        self._sticks_moving = velocity != (0.0, 0.0)
        return velocity
