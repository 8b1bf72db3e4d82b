"""The control terminal's menu without ROS or a terminal: keys in, orders and text out."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from clhero_gait_controller.terminal_menu import DOWN, UP, TerminalMenu, answer_text, key_from_sequence


def declaration(name, type="float", default="1.0", low=0.1, high=6.0, unit="rad/s", choices=()):
    return SimpleNamespace(name=name, type=type, default_value=default, min_value=low, max_value=high, unit=unit,
                           choices=list(choices), description=f"the {name}")


class FakeOrders:
    """Records orders; answers with a code per order (default success)."""

    def __init__(self, active: str = "", paused: bool = False) -> None:
        tripod = SimpleNamespace(pattern_name="alternating_tripod", state_ids=[1, 2, 3, 4],
                                 args=[declaration("ground_velocity")], current_args="ground_velocity: 1.0")
        stand = SimpleNamespace(pattern_name="stand_up", state_ids=[1], args=[], current_args="")
        self._status = SimpleNamespace(active_pattern=active, active_state=3 if active else -1, paused=paused,
                                       registered_patterns=["stand_up", "alternating_tripod"], patterns=[stand, tripod])
        self.sent: list[tuple] = []
        self.codes: dict[str, int] = {}
        self.estop = False

    def status(self):
        return self._status

    def _answer(self, order, *args):
        self.sent.append((order, *args))
        return SimpleNamespace(code=self.codes.get(order, 0), message=f"{order} done")

    def start(self, name, args=""):
        return self._answer("start", name, args)

    def stop(self, name):
        return self._answer("stop", name)

    def pause(self, name):
        return self._answer("pause", name)

    def resume(self, name):
        return self._answer("continue", name)

    def update_args(self, name, args):
        return self._answer("update_args", name, args)

    def force_state(self, name, state):
        return self._answer("force_state", name, state)

    def set_emergency_stop(self, engaged):
        self.sent.append(("emergency_stop", engaged))
        self.estop = engaged
        return True, "engaged" if engaged else "released"


def session(orders: FakeOrders, keys, lines=()):
    """Run the menu on scripted keys and lines; (the text written, the velocities published)."""
    keys, lines, written, velocities = list(keys), list(lines), [], []
    menu = TerminalMenu(orders, lambda: keys.pop(0), lambda prompt: (written.append(prompt), lines.pop(0))[1],
                        written.append, lambda linear, angular: velocities.append((linear, angular)),
                        lambda: orders.estop)
    menu.run()
    return "\n".join(written), velocities


def test_start_lists_the_registered_patterns_and_sends_the_chosen_one_with_args():
    orders = FakeOrders()
    text, _ = session(orders, ["1", "q"], ["2", "ground_velocity: 2.0"])
    assert "[1] stand_up" in text and "[2] alternating_tripod" in text
    assert "ground_velocity: float in [0.1, 6] rad/s, default 1.0, now 1.0" in text
    assert orders.sent == [("start", "alternating_tripod", "ground_velocity: 2.0")]
    assert "ok: start done" in text


def test_stop_pause_continue_ask_first_and_name_the_active_pattern():
    orders = FakeOrders(active="alternating_tripod")
    text, _ = session(orders, ["3", "y", "2", "n", "4", "y", "q"])
    assert "pause alternating_tripod? [y/n]" in text and "cancelled" in text
    assert orders.sent == [("pause", "alternating_tripod"), ("continue", "alternating_tripod")]
    assert "[active: alternating_tripod, state 3 |" in text
    paused = FakeOrders(active="turn", paused=True)
    text, _ = session(paused, ["4", "y", "q"])
    assert "continue turn (paused)?" in text and "PAUSED" in text


def test_refusals_are_shown_with_their_code_as_text():
    orders = FakeOrders(active="stand_up")
    orders.codes["update_args"] = 8
    text, _ = session(orders, ["6", "q"], ["2", "ground_velocity: 99"])
    assert "refused, arg out of range (8): update_args done" in text
    assert answer_text(-1, "no answer within 7 s").startswith("refused, no answer (-1)")


def test_force_state_offers_the_declared_states():
    orders = FakeOrders(active="alternating_tripod")
    text, _ = session(orders, ["5", "q"], ["2", "3"])
    assert "state id (0, 1, 2, 3, 4;" in text and orders.sent == [("force_state", "alternating_tripod", "3")]


def test_bad_choices_and_unknown_keys_change_nothing():
    orders = FakeOrders()
    text, _ = session(orders, ["x", "1", "1", "2", "q"], ["9", "", "abc"])
    assert "unknown key 'x'" in text and "'9' is not one of 1..2" in text and "cancelled" in text
    assert "no active pattern to stop" in text
    assert orders.sent == []


def test_the_emergency_stop_toggles_after_confirmation():
    orders = FakeOrders()
    text, _ = session(orders, ["7", "y", "7", "y", "q"])
    assert orders.sent == [("emergency_stop", True), ("emergency_stop", False)]
    assert "engage the emergency stop?" in text and "release the emergency stop?" in text


def test_drive_mode_steps_the_velocity_zeroes_it_and_stops_on_leaving():
    orders = FakeOrders()
    _, velocities = session(orders, ["d", "w", UP, "a", DOWN, " ", "s", "x", "q"])
    assert velocities[:5] == [(0.0, 0.0), (0.025, 0.0), (0.05, 0.0), (0.05, 0.1), (0.025, 0.1)]
    assert velocities[5] == (0.0, 0.0) and velocities[6] == (-0.025, 0.0)
    assert velocities[-1] == (0.0, 0.0)


@pytest.mark.parametrize("quit_key", ["q", "\x03", "\x04"])
def test_q_ctrl_c_and_ctrl_d_quit(quit_key):
    text, _ = session(FakeOrders(), [quit_key])
    assert text.endswith("bye")


def test_arrow_escape_sequences_become_keys():
    assert key_from_sequence(["\x1b", "[", "A"]) == UP and key_from_sequence(["\x1b", "[", "B"]) == DOWN
    assert key_from_sequence(["\x1b"]) == "\x1b"


def test_the_status_line_is_redrawn_in_place_when_it_changes_while_no_key_comes():
    orders = FakeOrders()
    waiting = SimpleNamespace(**{**orders._status.__dict__})
    statuses = [None, None, waiting]
    orders.status = lambda: statuses.pop(0) if len(statuses) > 1 else statuses[0]
    text, _ = session(orders, [None, None, "q"])
    assert text.count("no gait pattern interface yet") == 1  # unchanged: not drawn again
    assert "\r\x1b[K[active: none | 2 patterns registered]" in text
