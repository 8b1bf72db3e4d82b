"""The gait search's plain parts (no simulation): the front and the pick, the args the gait
refuses, the trial's constraints and objectives, the counted window, gait files and a pattern's
defaults from one (clhero_harness.gait_search, gait_trial; clhero_core.gait_params)."""

from __future__ import annotations

import math

import pytest

from clhero_core.gait_params import GaitParams, args_text, load_gait_params, write_gait_params
from clhero_core.robot_geometry import MAX_LEG_VELOCITY
from clhero_gait_controller.pattern_args import ArgError, ArgSet
from clhero_gait_controller.patterns.tripod import WALKING_ARGS, WALKING_CONSTRAINTS
from clhero_harness.gait_search import (SEARCH_SPACE, THESIS_GAIT, Measured, dominates, is_thesis_gait,
    pareto_front, pick, refusal)
from clhero_harness.gait_study import EXCEEDS_MOTOR, WALKS, refused_run
from clhero_harness.gait_trial import (NOT_WALKED_COST_OF_TRANSPORT, WARM_UP_CYCLES, TrialLimits, TrialResult,
    counted_boundaries, trial_feasibility)


def measured(number: int, speed: float, cost: float, feasible: bool = True) -> Measured:
    return Measured(number, dict(THESIS_GAIT), speed, cost, feasible)


# ----------------------------------------------------------------- the front
def test_dominance_needs_one_better_and_none_worse():
    assert dominates(measured(0, 0.2, 1.0), measured(1, 0.1, 2.0))
    assert dominates(measured(0, 0.2, 1.0), measured(1, 0.2, 1.5))  # as fast, cheaper
    assert dominates(measured(0, 0.25, 1.0), measured(1, 0.2, 1.0))  # as cheap, faster
    assert not dominates(measured(0, 0.2, 1.0), measured(1, 0.2, 1.0))  # equal
    assert not dominates(measured(0, 0.3, 2.0), measured(1, 0.2, 1.0))  # faster but dearer
    assert not dominates(measured(1, 0.1, 2.0), measured(0, 0.2, 1.0))


def test_the_front_keeps_the_feasible_undominated_trials_fastest_first():
    trials = [measured(0, 0.10, 1.0), measured(1, 0.20, 1.5), measured(2, 0.15, 2.0),  # 2 dominated by 1
              measured(3, 0.30, 3.0), measured(4, 0.40, 0.5, feasible=False), measured(5, 0.05, 0.9)]
    assert [trial.number for trial in pareto_front(trials)] == [3, 1, 0, 5]


def test_the_pick_is_the_fastest_or_the_cheapest_of_the_front():
    front = pareto_front([measured(0, 0.10, 1.0), measured(1, 0.20, 1.5), measured(3, 0.30, 3.0)])
    assert pick(front, "fastest").number == 3
    assert pick(front, "efficient").number == 0
    assert pick([], "fastest") is None
    with pytest.raises(ValueError, match="pick"):
        pick(front, "prettiest")


def test_the_thesis_gait_is_known_by_its_args():
    assert is_thesis_gait(THESIS_GAIT)
    assert not is_thesis_gait({**THESIS_GAIT, "stance_centre": 0.01})
    assert not is_thesis_gait({**THESIS_GAIT, "ground_velocity": 1.001})


# ----------------------------------------------------------------- what the gait refuses
def test_the_search_space_is_within_what_the_gait_accepts_at_its_corners():
    for name, (low, high) in SEARCH_SPACE.items():
        spec = dict((spec.name, spec) for spec in WALKING_ARGS)[name]
        assert spec.minimum <= low < high <= spec.maximum, name


def test_refusal_names_the_limit_and_passes_what_the_gait_walks():
    assert refusal(THESIS_GAIT) is None
    fast = {**THESIS_GAIT, "ground_angle": math.radians(30.0), "ground_velocity": 5.0}  # aerial 55 rad/s
    assert "air_velocity" in refusal(fast)
    assert refusal({**THESIS_GAIT, "ground_angle": math.radians(120.0),
                    "stance_centre": SEARCH_SPACE["stance_centre"][1]}) is None  # 3.54 rad of the window's 3.62
    wide = {**THESIS_GAIT, "ground_angle": math.radians(150.0), "stance_centre": 0.6}
    assert "wide_side_sweep" in refusal(wide)
    assert "flight_velocity" in refusal({**THESIS_GAIT, "flight_velocity": MAX_LEG_VELOCITY + 0.1})


# ----------------------------------------------------------------- constraints and objectives
def walked(tilt_deg: float = 5.0, lowest_hip_m: float = 0.13, saturated: float = 0.0, fastest_leg: float = 10.0,
           speed: float = 0.15, cost: float = 1.2) -> TrialResult:
    base = refused_run(60.0, 1.0, 0.08, "")
    measures = base.__class__(**{**base.__dict__, "outcome": WALKS, "average_speed_m_per_s": speed,
                                 "cost_of_transport": cost, "max_tilt_deg": tilt_deg, "saturated_share": saturated})
    return TrialResult(measures, lowest_hip_m, fastest_leg)


def test_each_limit_is_met_just_inside_and_not_just_outside():
    limits = TrialLimits()
    eps = 1e-9
    assert all(value <= 0.0 for value in trial_feasibility(walked(), limits).values())
    inside = {"tilt_deg": walked(tilt_deg=limits.max_tilt_deg - eps),
              "hip_height_m": walked(lowest_hip_m=limits.min_hip_height_m + eps),
              "torque_saturation": walked(saturated=limits.max_saturated_share - eps),
              "leg_speed_rad_per_s": walked(fastest_leg=limits.max_leg_speed_rad_per_s - eps)}
    outside = {"tilt_deg": walked(tilt_deg=limits.max_tilt_deg + eps),
               "hip_height_m": walked(lowest_hip_m=limits.min_hip_height_m - eps),
               "torque_saturation": walked(saturated=limits.max_saturated_share + eps),
               "leg_speed_rad_per_s": walked(fastest_leg=limits.max_leg_speed_rad_per_s + eps)}
    for name, result in inside.items():
        assert trial_feasibility(result, limits)[name] <= 0.0, name
    for name, result in outside.items():
        values = trial_feasibility(result, limits)
        assert values[name] > 0.0, name
        assert all(value <= 0.0 for other, value in values.items() if other != name), name


def test_a_trial_that_did_not_walk_is_infeasible_and_gets_the_worst_objectives():
    stalled = TrialResult(refused_run(60.0, 1.0, 0.08, "refused", EXCEEDS_MOTOR), math.nan, math.nan)
    constraints = trial_feasibility(stalled)
    assert constraints["walked"] > 0.0
    assert constraints["hip_height_m"] > 0.0 and constraints["leg_speed_rad_per_s"] > 0.0  # not measured: not met
    assert stalled.objectives() == (0.0, NOT_WALKED_COST_OF_TRANSPORT)
    assert walked(speed=0.2, cost=1.1).objectives() == (0.2, 1.1)
    assert trial_feasibility(walked())["walked"] == 0.0


def test_a_trial_result_survives_its_trip_through_the_storage():
    result = walked(speed=0.123456789, cost=1.23456789)
    assert TrialResult.from_dict(result.as_dict()) == result


def test_the_counted_window_leaves_the_warm_up_out():
    entries = [0.5 * index for index in range(12)]
    assert counted_boundaries(entries, 3) == entries[2 * WARM_UP_CYCLES:2 * WARM_UP_CYCLES + 7]
    assert counted_boundaries(entries[:5], 3) == entries[2:5]  # too few: the trial says so


# ----------------------------------------------------------------- gait files
def test_a_gait_file_round_trips_to_the_last_bit(tmp_path):
    args = {"ground_angle": 0.7541223898293329, "ground_velocity": 1.007862271228388, "flight_velocity": 7.0,
            "stance_centre": -0.22367839514758014}
    path = tmp_path / "best.yaml"
    write_gait_params(path, GaitParams("alternating_tripod", args, {"trial": 2, "speed_m_per_s": 0.1753}), "found")
    loaded = load_gait_params(path)
    assert loaded.pattern == "alternating_tripod" and dict(loaded.args) == args
    assert loaded.found["trial"] == 2
    assert path.read_text().startswith("# found\n")
    values = ArgSet.from_specs(WALKING_ARGS, WALKING_CONSTRAINTS).validate(loaded.args_text())
    assert values == args  # the pattern parses back the very floats


@pytest.mark.parametrize("text, why", [
    ("pattern: alternating_tripod\n", "'args'"),
    ("args: {ground_angle: 1.0}\n", "'pattern'"),
    ("pattern: alternating_tripod\nargs: {ground_angle: .nan}\n", "finite"),
    ("pattern: alternating_tripod\nargs: {ground_angle: true}\n", "finite"),
    ("pattern: alternating_tripod\nargs: {ground_angle: 1.0}\nfound: 3\n", "'found'"),
    ("pattern: [unclosed\n", "cannot read"),
])
def test_a_file_that_is_not_a_gait_file_is_refused_with_the_reason(tmp_path, text, why):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=why):
        load_gait_params(path)
    with pytest.raises(ValueError, match="cannot read"):
        load_gait_params(tmp_path / "missing.yaml")


def test_args_text_writes_floats_whole_and_choices_as_they_are():
    assert args_text({"ground_angle": 0.1 + 0.2, "direction": "backward", "cycles": 3}) == \
        "ground_angle: 0.30000000000000004, direction: backward, cycles: 3"


def test_a_pattern_takes_a_gait_as_its_defaults_and_refuses_what_it_would_refuse():
    args = ArgSet.from_specs(WALKING_ARGS, WALKING_CONSTRAINTS)
    found = args.with_defaults("ground_angle: 0.9, flight_velocity: 8.0")
    assert found.values["ground_angle"] == 0.9 and found.specs["ground_angle"].default == 0.9
    assert found.values["ground_velocity"] == args.values["ground_velocity"]  # the rest as declared
    assert args.values["ground_angle"] == 1.047  # the original set is unchanged
    with pytest.raises(ArgError, match="air_velocity"):
        args.with_defaults("ground_angle: 0.3, ground_velocity: 5.0")
    with pytest.raises(ArgError, match="unknown"):
        args.with_defaults("gallop: 1.0")
