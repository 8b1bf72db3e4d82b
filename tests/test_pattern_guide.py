"""The example pattern of docs/writing-a-pattern.md is real code: under 40 lines, and it runs its FSM on the chain."""

from __future__ import annotations

import pathlib
import re

import rclpy

from chain_helpers import Chain
from clhero_gait_controller.response_codes import ControlAnswer

GUIDE = pathlib.Path(__file__).resolve().parents[1] / "docs" / "writing-a-pattern.md"


def example_source() -> str:
    text = GUIDE.read_text()
    section = text[text.index("## Writing a gait pattern"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_guide_pattern_is_short_and_alternates_its_states():
    source = example_source()
    assert len(source.strip().splitlines()) < 40
    namespace: dict = {}
    exec(compile(source, "the guide's example", "exec"), namespace)
    rclpy.init()
    context = rclpy.get_default_context()
    chain = Chain(context)
    try:
        chain.add_patterns(namespace["build"]())
        commander = chain.commander
        assert commander.wait_for_patterns(["tripod_swing"], 15.0)
        assert commander.start("tripod_swing", "velocity: 3.0").ok
        for state in (2, 1, 2):  # the two states alternate as the legs arrive
            assert commander.wait_for_status(lambda s, wanted=state: s.active_state == wanted, 10.0), state
        assert commander.update_args("tripod_swing", "swing_angle: 2.0").code == ControlAnswer.ARG_OUT_OF_RANGE
        assert commander.stop("tripod_swing").ok
    finally:
        chain.close()
        rclpy.shutdown()
