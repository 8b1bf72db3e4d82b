"""How SimulatedRobot.cross judges a crossing: at the first pose past the goal or tilted past the
limit, not at the last pose recorded (which comes after the halt)."""

from __future__ import annotations

import math

from clhero_harness.sim_session import PoseSample, crossing_result

LIMIT = math.radians(70.0)


def pose(time: float, x: float, pitch_deg: float = 0.0) -> PoseSample:
    return PoseSample(time, x, 0.0, 0.15, 0.0, math.radians(pitch_deg), 0.0)


def test_a_body_that_rocks_back_after_the_goal_has_reached_it():
    walked = [pose(0.0, 0.0), pose(1.0, 0.6), pose(2.0, 1.01, pitch_deg=20.0), pose(2.1, 0.99, pitch_deg=25.0)]
    result = crossing_result("step_climb", 1.0, LIMIT, walked[0], walked)
    assert result.reached and not result.fell
    assert result.end == walked[2]
    assert result.max_tilt_rad == math.radians(20.0)  # what followed the goal does not count


def test_tilting_past_the_limit_ends_the_crossing_as_a_fall():
    walked = [pose(0.0, 0.0), pose(1.0, 0.4, pitch_deg=75.0), pose(2.0, 1.2, pitch_deg=10.0)]
    result = crossing_result("step_climb", 1.0, LIMIT, walked[0], walked)
    assert result.fell and not result.reached and result.end == walked[1]


def test_neither_ends_at_the_last_pose():
    walked = [pose(0.0, 0.0), pose(1.0, 0.18), pose(2.0, 0.18, pitch_deg=12.0)]
    result = crossing_result("alternating_tripod", 1.0, LIMIT, walked[0], walked)
    assert not result.reached and not result.fell and result.end == walked[2]
    assert result.max_tilt_rad == math.radians(12.0)
    assert crossing_result("alternating_tripod", 1.0, LIMIT, walked[0], []).end == walked[0]
