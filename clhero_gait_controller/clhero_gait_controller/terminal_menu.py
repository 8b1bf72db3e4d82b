"""The control terminal's menu (thesis 9.1), as plain Python over an order-giving interface.

Single keys: [1] start, [2] stop, [3] pause, [4] continue, [5] force state, [6] update
arguments, [7] emergency stop / release, [d] drive mode, [h] help, [q] quit (Ctrl-C and Ctrl-D
too). Patterns are listed fresh from the manager's latest status each time. Every answer is
shown with its code as text. `TerminalMenu` reads keys and lines and writes text through the
functions it is given, so it runs the same in a raw terminal (control_terminal) and in tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Protocol, Sequence

from .response_codes import ControlAnswer

HELP = """\
[1] start a pattern      [2] stop      [3] pause      [4] continue
[5] force a state        [6] update a pattern's arguments
[7] emergency stop / release           [d] drive mode (cmd_vel)
[h] this help            [q] quit"""

DRIVE_HELP = "drive mode: w/s or up/down = faster/slower, a/d or left/right = turn left/right, " \
             "space = stop, any other key leaves"
#: Keys the terminal maps arrow escape sequences to.
UP, DOWN, LEFT, RIGHT = "up", "down", "left", "right"
QUIT_KEYS = ("q", "\x03", "\x04")


class OrderResultLike(Protocol):
    code: int
    message: str


class Orders(Protocol):
    """What the menu needs of a GaitCommander."""

    def status(self): ...
    def start(self, pattern_name: str, args: str = "") -> OrderResultLike: ...
    def stop(self, pattern_name: str) -> OrderResultLike: ...
    def pause(self, pattern_name: str) -> OrderResultLike: ...
    def resume(self, pattern_name: str) -> OrderResultLike: ...
    def update_args(self, pattern_name: str, args: str) -> OrderResultLike: ...
    def force_state(self, pattern_name: str, state_id: int | str) -> OrderResultLike: ...
    def set_emergency_stop(self, engaged: bool) -> tuple[bool, str]: ...


@dataclass
class DriveSettings:
    linear_step: float = 0.025  # [m/s] per key
    angular_step: float = 0.1  # [rad/s] per key
    max_linear: float = 0.3
    max_angular: float = 1.0


def answer_text(code: int, message: str) -> str:
    """'ok' or 'refused: <CODE NAME> (<code>): message'."""
    if code == ControlAnswer.SUCCESS:
        return f"ok: {message}" if message else "ok"
    try:
        name = ControlAnswer(code).name.replace("_", " ").lower()
    except ValueError:
        name = "no answer" if code < 0 else "unknown answer"
    return f"refused, {name} ({code}): {message}"


def status_line(status, emergency_stop: Optional[bool], link: Optional[str] = None) -> str:
    """The one-line status: the active pattern, the e-stop, and (link) the operator link."""
    shown_link = f" | {link}" if link else ""
    if status is None:
        return f"[no gait pattern interface yet: waiting for gait_manager_status{shown_link}]"
    active = status.active_pattern or "none"
    state = f", state {status.active_state}" if status.active_pattern else ""
    paused = ", PAUSED" if status.paused else ""
    stop = {None: "", True: " | EMERGENCY STOP ENGAGED", False: ""}[emergency_stop]
    return (f"[active: {active}{state}{paused} | {len(status.registered_patterns)} patterns registered{stop}"
            f"{shown_link}]")


def describe_arg(declaration, current: str) -> str:
    """One declared argument: name, type, default, range or choices, unit, current value."""
    bounds = ""
    if declaration.type in ("float", "int"):
        low, high = declaration.min_value, declaration.max_value
        if math.isfinite(low) or math.isfinite(high):
            bounds = f" in [{low:g}, {high:g}]"
    elif declaration.choices:
        bounds = f" one of {'|'.join(declaration.choices)}"
    unit = f" {declaration.unit}" if declaration.unit else ""
    return (f"  {declaration.name}: {declaration.type}{bounds}{unit}, default {declaration.default_value}, "
            f"now {current or '?'} — {declaration.description}")


def current_values(args_text: str) -> dict[str, str]:
    values = {}
    for part in args_text.split(","):
        if ":" in part:
            name, value = part.split(":", 1)
            values[name.strip()] = value.strip()
    return values


class TerminalMenu:
    """One terminal session: `run()` until the user quits."""

    def __init__(self, orders: Orders, read_key: Callable[[], Optional[str]], read_line: Callable[[str], Optional[str]],
                 write: Callable[[str], None], publish_velocity: Callable[[float, float], None],
                 emergency_stop: Callable[[], Optional[bool]] = lambda: None,
                 drive: DriveSettings = DriveSettings(), link: Callable[[], Optional[str]] = lambda: None,
                 gait_args: Optional[dict[str, str]] = None) -> None:
        """gait_args: {pattern: args text} a start of that pattern sends on Enter (a gait file's,
        control_terminal --gait-params)."""
        self.orders, self.read_key, self.read_line, self.write = orders, read_key, read_line, write
        self.publish_velocity, self.emergency_stop, self.drive_settings = publish_velocity, emergency_stop, drive
        self.link = link
        self.gait_args = dict(gait_args or {})

    def run(self) -> None:
        """The main loop. read_key may return None when no key came for a while: the status line
        is then rewritten in place if it changed (a manager coming up, a pattern changing state)."""
        self.write("CLHeRo control terminal\n" + HELP)
        shown: Optional[str] = None
        while True:
            line = status_line(self.orders.status(), self.emergency_stop(), self.link())
            if line != shown:
                self.write(("\r\x1b[K" if shown is not None else "") + line + "  key: ")
                shown = line
            key = self.read_key()
            if key is None:
                continue
            shown = None
            if key in QUIT_KEYS:
                self.write("bye")
                return
            action = {"1": self.start, "2": lambda: self.confirmed_order("stop"),
                      "3": lambda: self.confirmed_order("pause"), "4": lambda: self.confirmed_order("continue"),
                      "5": self.force_state, "6": self.update_args, "7": self.toggle_emergency_stop,
                      "d": self.drive, "h": lambda: self.write(HELP)}.get(key)
            if action is None:
                self.write(f"unknown key {key!r}: [h] for help")
                continue
            action()

    # ----------------------------------------------------------------- helpers
    def registered(self) -> list:
        status = self.orders.status()
        return list(status.patterns) if status is not None else []

    def pick_pattern(self, what: str) -> Optional[object]:
        patterns = self.registered()
        if not patterns:
            self.write("no pattern registered (is the gait pattern interface up?)")
            return None
        self.write(f"{what}:\n" + "\n".join(f"  [{index}] {info.pattern_name}" for index, info
                                             in enumerate(patterns, start=1)))
        chosen = self.read_line("number (Enter = cancel): ")
        if not chosen:
            self.write("cancelled")
            return None
        if not chosen.strip().isdigit() or not 1 <= int(chosen) <= len(patterns):
            self.write(f"{chosen!r} is not one of 1..{len(patterns)}")
            return None
        return patterns[int(chosen) - 1]

    def show(self, result: OrderResultLike) -> None:
        self.write(answer_text(result.code, result.message))

    def key(self) -> str:
        """The next key, waiting as long as it takes."""
        while True:
            key = self.read_key()
            if key is not None:
                return key

    def confirm(self, question: str) -> bool:
        self.write(f"{question} [y/n] ")
        answer = self.key()
        if answer.lower() != "y":
            self.write("cancelled")
            return False
        return True

    # ----------------------------------------------------------------- actions
    def start(self) -> None:
        info = self.pick_pattern("start which pattern")
        if info is None:
            return
        if info.args:
            values = current_values(info.current_args)
            self.write("its arguments:\n" + "\n".join(describe_arg(arg, values.get(arg.name, "")) for arg in info.args))
        from_file = self.gait_args.get(info.pattern_name)
        args = self.read_line("args as 'name: value, ...' (Enter = "
                              + (f"the gait file's: {from_file}): " if from_file else "current): "))
        if args is None:
            self.write("cancelled")
            return
        self.show(self.orders.start(info.pattern_name, args.strip() or from_file or ""))

    def confirmed_order(self, order: str) -> None:
        status = self.orders.status()
        name = status.active_pattern if status is not None else ""
        if not name:
            self.write(f"no active pattern to {order}")
            return
        shown = f"{name} (paused)" if status.paused else name
        if not self.confirm(f"{order} {shown}?"):
            return
        call = {"stop": self.orders.stop, "pause": self.orders.pause, "continue": self.orders.resume}[order]
        self.show(call(name))

    def force_state(self) -> None:
        info = self.pick_pattern("force a state of which pattern")
        if info is None:
            return
        states = sorted(set(info.state_ids) | {0})
        state = self.read_line(f"state id ({', '.join(str(state) for state in states)}; Enter = cancel): ")
        if not state:
            self.write("cancelled")
            return
        self.show(self.orders.force_state(info.pattern_name, state.strip()))

    def update_args(self) -> None:
        info = self.pick_pattern("update the arguments of which pattern")
        if info is None:
            return
        if not info.args:
            self.write(f"{info.pattern_name} declares no arguments")
            return
        values = current_values(info.current_args)
        self.write("\n".join(describe_arg(arg, values.get(arg.name, "")) for arg in info.args))
        text = self.read_line("new values as 'name: value, ...' (Enter = cancel): ")
        if not text:
            self.write("cancelled")
            return
        self.show(self.orders.update_args(info.pattern_name, text.strip()))

    def toggle_emergency_stop(self) -> None:
        engaged = self.emergency_stop()
        engage = not engaged if engaged is not None else True
        if not self.confirm("engage the emergency stop?" if engage else "release the emergency stop?"):
            return
        ok, message = self.orders.set_emergency_stop(engage)
        self.write(("ok: " if ok else "failed: ") + message)

    def drive(self) -> None:
        """Arrow keys or w/a/s/d change the commanded velocity, space zeroes it, any other key leaves."""
        settings = self.drive_settings
        linear = angular = 0.0
        self.write(DRIVE_HELP)
        while True:
            self.publish_velocity(linear, angular)
            self.write(f"cmd_vel: linear.x {linear:+.3f} m/s, angular.z {angular:+.2f} rad/s")
            key = self.key()
            changes = {"w": (settings.linear_step, 0.0), UP: (settings.linear_step, 0.0),
                       "s": (-settings.linear_step, 0.0), DOWN: (-settings.linear_step, 0.0),
                       "a": (0.0, settings.angular_step), LEFT: (0.0, settings.angular_step),
                       "d": (0.0, -settings.angular_step), RIGHT: (0.0, -settings.angular_step)}
            if key == " ":
                linear = angular = 0.0
            elif key in changes:
                linear = _clamp(round(linear + changes[key][0], 6), settings.max_linear)
                angular = _clamp(round(angular + changes[key][1], 6), settings.max_angular)
            else:
                self.publish_velocity(0.0, 0.0)
                self.write("left drive mode (cmd_vel zero)")
                return


def _clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


def key_from_sequence(sequence: Sequence[str]) -> str:
    """An arrow key's escape sequence (ESC [ A..D) as UP/DOWN/RIGHT/LEFT; anything else as is."""
    text = "".join(sequence)
    return {"\x1b[A": UP, "\x1b[B": DOWN, "\x1b[C": RIGHT, "\x1b[D": LEFT}.get(text, text)
