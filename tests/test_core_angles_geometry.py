import math

import pytest

from clhero_core import angles
from clhero_core.robot_geometry import (HIP_POSITIONS_M, LEFT_LEGS, TRIPOD_1, TRIPOD_2, as_leg_list, leg_index,
    side_of, tripod_of)


def test_wrap_to_2pi_range_and_edges():
    assert angles.wrap_to_2pi(0.0) == 0.0
    assert angles.wrap_to_2pi(2 * math.pi) == 0.0
    assert angles.wrap_to_2pi(-1e-18) == 0.0
    assert angles.wrap_to_2pi(-math.pi / 2) == pytest.approx(3 * math.pi / 2)
    assert angles.wrap_to_2pi(7 * math.pi) == pytest.approx(math.pi)
    for value in (-100.0, -1.0, 0.5, 6.3, 1000.0):
        assert 0.0 <= angles.wrap_to_2pi(value) < 2 * math.pi


def test_wrap_aware_distance_across_zero():
    assert math.degrees(angles.angular_distance(math.radians(359.5), 0.0)) == pytest.approx(0.5)
    assert angles.is_near(math.radians(359.5), 0.0, math.radians(1.0))
    assert not angles.is_near(math.radians(357.0), 0.0, math.radians(1.0))
    assert math.degrees(angles.signed_difference(math.radians(1), math.radians(359))) == pytest.approx(2.0)
    assert math.degrees(angles.signed_difference(math.radians(359), math.radians(1))) == pytest.approx(-2.0)
    assert angles.all_near([0.001, 2 * math.pi - 0.001], 0.0, 0.01)
    assert not angles.all_near([0.001, 1.0], 0.0, 0.01)


def test_distance_in_sense_honours_turning_sense():
    quarter = math.pi / 2
    assert angles.distance_in_sense(0.0, quarter, +1) == pytest.approx(quarter)
    assert angles.distance_in_sense(0.0, quarter, -1) == pytest.approx(3 * quarter)
    assert angles.distance_in_sense(math.radians(350), math.radians(10), +1) == pytest.approx(math.radians(20))
    with pytest.raises(ValueError):
        angles.distance_in_sense(0.0, 1.0, 0.0)


def test_geometry_conventions():
    assert set(TRIPOD_1) | set(TRIPOD_2) == {1, 2, 3, 4, 5, 6}
    assert not set(TRIPOD_1) & set(TRIPOD_2)
    for leg in LEFT_LEGS:
        assert HIP_POSITIONS_M[leg][1] > 0 and side_of(leg) == "left"
    # each tripod has legs on both sides, front-and-rear on one side, the middle on the other
    assert {side_of(leg) for leg in TRIPOD_1} == {"left", "right"}
    assert tripod_of(4) == 1 and tripod_of(3) == 2
    assert leg_index(1) == 0 and leg_index(6) == 5
    for bad in (0, 7, True, 2.0, "1"):
        with pytest.raises(ValueError):
            leg_index(bad)
    assert as_leg_list([3, 1, 3]) == [3, 1]
    with pytest.raises(ValueError):
        as_leg_list([])
