"""The gait study's measures (clhero_harness.gait_study.measure_walk) against an independent
computation on an irregular walk: boundaries on the samples, a step lasting 0.8 s (so that no
factor of one hides a product), a speed that varies within each step, a heading across +-pi,
torques at exactly the saturation edge, a step with no sample; and the edges: one step, two
poses, one pose, no leg samples, one and two leg samples, standing still, drifting backwards,
the refusals' rows, the judgements' texts with their figures, the grid's rounding, the module
free of rclpy."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from clhero_core.leg_geometry import cycloid_half_step
from clhero_core.robot_geometry import PEAK_LEG_TORQUE_NM
from clhero_gait_controller.gait_math import air_velocity
from clhero_harness.gait_study import (EXCEEDS_MOTOR, TOO_SLOW, Judgement, grid_key, judge, measure_walk,
                                       measured_until, refused_run)
from clhero_harness.sim_records import LegSample, PoseSample

RATE_HZ = 200
STEP_SAMPLES = 160  # 0.8 s a step
STEPS = 4
ANGLE_DEG = 60.0
VELOCITY = math.radians(ANGLE_DEG) / 0.8
RADIUS, MASS = 0.08, 6.2
JUDGEMENT = Judgement()
EDGE_TORQUE = PEAK_LEG_TORQUE_NM - JUDGEMENT.saturation_margin_nm


def sample_time(index: int) -> float:
    return index / RATE_HZ


#: Samples after each boundary where the height dips: one just inside the transition's search
#: (a quarter step, 40 samples) and a deeper one just outside it.
DIP_INSIDE, DIP_OUTSIDE = 38, 42


def irregular_walk(gaps: tuple[int, ...] = (), strict: bool = False, steps: int = STEPS):
    """Poses from 0.5 s before the first boundary to 0.5 s after the last, moving faster in the
    middle of each step, heading through +pi, the height higher at every other boundary and
    dipping near each; legs whose torque and speed vary, some at exactly the saturation edge and
    some at the peak. gaps: steps with no pose inside them (strict: but their boundaries')."""
    first, last = 100, 100 + steps * STEP_SAMPLES
    boundaries = [sample_time(first + k * STEP_SAMPLES) for k in range(steps + 1)]
    margin = -1e-6 if strict else 1e-6
    holes = [(boundaries[step] - margin, boundaries[step + 1] + margin) for step in gaps]
    poses, legs = [], []
    for index in range(first - 100, last + 100):
        time = sample_time(index)
        phase = 2.0 * math.pi * (time - boundaries[0]) / 0.8
        x = 0.04 * time / 0.8 + 0.01 * math.sin(phase)  # 40 mm a step, faster mid-step
        yaw = math.remainder(math.pi - 0.3 + 0.15 * time, 2.0 * math.pi)  # through +pi to -pi
        z = 0.15 + 0.004 * math.sin(phase / 2.0) ** 2 + 0.0005 * math.sin(7.0 * time)
        offset = (index - first) % STEP_SAMPLES
        if offset == 0:
            z += 0.001 * (((index - first) // STEP_SAMPLES) % 2)
        z -= {DIP_INSIDE: 0.002, DIP_OUTSIDE: 0.003}.get(offset, 0.0)
        if not any(low < time < high for low, high in holes):
            poses.append(PoseSample(time, x * math.cos(yaw), x * math.sin(yaw) + 0.002 * time, z,
                                    0.01 * math.sin(3.0 * time), 0.02 * math.cos(5.0 * time), yaw))
        torques = tuple(EDGE_TORQUE if (index + leg) % 17 == 0 else PEAK_LEG_TORQUE_NM if (index + leg) % 23 == 0
                        else 1.0 + 0.3 * math.sin(time + leg) for leg in range(6))
        velocities = tuple(2.0 * math.cos(1.3 * time + leg) for leg in range(6))
        legs.append(LegSample(time, (0.0,) * 6, velocities, torques))
    return poses, legs, boundaries


def walk_of(poses, legs, boundaries, judgement: Judgement = JUDGEMENT):
    """The walk measured at the module's grid point, leg radius and mass."""
    return measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS, judgement)


def expected_measures(poses, legs, boundaries) -> dict[str, float]:
    """The measures written out again, without the module's code (numpy where it can)."""
    begin, end = boundaries[0], boundaries[-1]
    window = [pose for pose in poses if begin <= pose.time <= end]
    step_duration = (end - begin) / (len(boundaries) - 1)

    def nearest(time):
        return window[int(np.argmin([abs(pose.time - time) for pose in window]))]

    def along_and_across(a, b):
        dx, dy = b.x - a.x, b.y - a.y
        return dx * math.cos(a.yaw) + dy * math.sin(a.yaw), -dx * math.sin(a.yaw) + dy * math.cos(a.yaw)

    def trough(time):
        return min(pose.z for pose in poses if abs(pose.time - time) <= 0.25 * step_duration)

    distances, apexes, lambdas = [], [], []
    for b0, b1 in zip(boundaries, boundaries[1:]):
        inside = [pose for pose in window if b0 <= pose.time <= b1]
        if inside:
            distances.append(along_and_across(nearest(b0), nearest(b1))[0])
            apexes.append(max(pose.z for pose in inside))
            lambdas.append(apexes[-1] - (trough(b0) + trough(b1)) / 2.0)
    along, across = along_and_across(window[0], window[-1])
    yaws = np.array([pose.yaw for pose in window])
    turned = np.angle(np.exp(1j * np.diff(yaws)))  # each change wrapped to (-pi, pi]
    counted = [sample for sample in legs if begin <= sample.time <= end]
    power = np.array([np.sum(np.abs(np.array(s.efforts) * np.array(s.velocities))) for s in counted])
    times = np.array([s.time for s in counted])
    energy = float(np.sum((power[1:] + power[:-1]) / 2.0 * np.diff(times)))
    torques = np.abs(np.array([s.efforts for s in counted])).ravel()
    heading = math.degrees(abs(float(np.sum(turned))))
    return {"steps": len(distances), "distance_per_step_m": float(np.mean(distances)),
            "apex_m": float(np.mean(apexes)), "lambda_m": float(np.mean(lambdas)),
            "average_speed_m_per_s": along / (window[-1].time - window[0].time),
            "cost_of_transport": energy / (MASS * 9.81 * along), "peak_torque_nm": float(torques.max()),
            "rms_torque_nm": float(np.sqrt(np.mean(torques ** 2))),
            "saturated_share": float(np.mean(torques >= EDGE_TORQUE)),
            "max_tilt_deg": math.degrees(max(max(abs(p.roll), abs(p.pitch)) for p in window)),
            "heading_change_deg_per_m": heading / along, "lateral_drift_m": across}


@pytest.mark.parametrize("gaps, strict, steps, counted", [((), False, 4, 4), ((), False, 3, 3), ((1,), False, 4, 3),
                                                          ((1, 2), True, 4, 4)])
def test_the_measures_of_an_irregular_walk_are_those_computed_independently(gaps, strict, steps, counted):
    poses, legs, boundaries = irregular_walk(gaps, strict, steps)
    measures = walk_of(poses, legs, boundaries)
    expected = expected_measures(poses, legs, boundaries)
    assert measures.steps == expected["steps"] == counted
    for name, value in expected.items():
        assert getattr(measures, name) == pytest.approx(value, rel=1e-9, abs=1e-12), name
    assert 0.0 < measures.saturated_share < 0.2  # the edge and the peak count as saturated
    predicted = cycloid_half_step(RADIUS, math.radians(ANGLE_DEG))
    assert measures.nominal_speed_m_per_s == pytest.approx(predicted * VELOCITY / math.radians(ANGLE_DEG), rel=1e-12)
    assert measures.air_velocity_rad_per_s == pytest.approx(air_velocity(math.radians(ANGLE_DEG), VELOCITY))


def straight_walk(seconds: float, speed: float = 0.05, legs_every: int = 1):
    samples = int(round(seconds * RATE_HZ))
    poses = [PoseSample(sample_time(i), speed * sample_time(i), 0.0, 0.15, 0.0, 0.0, 0.0) for i in range(samples + 1)]
    legs = [LegSample(sample_time(i), (0.0,) * 6, (1.0,) * 6, (2.0,) * 6) for i in range(0, samples + 1, legs_every)]
    return poses, legs


def test_one_step_two_poses_and_a_short_walk_are_measured_and_one_pose_is_no_step():
    poses, legs = straight_walk(0.5)
    one_step = walk_of(poses, legs, [0.0, 0.5])
    assert one_step.steps == 1 and one_step.average_speed_m_per_s == pytest.approx(0.05, rel=1e-9)
    two_poses = walk_of([poses[0], poses[-1]], legs, [0.0, 0.5])
    assert two_poses.steps == 1 and two_poses.distance_per_step_m == pytest.approx(0.025, rel=1e-9)
    lone = walk_of([poses[50]], legs, [0.0, 0.5])
    assert lone.outcome == TOO_SLOW and lone.note == "no whole step recorded"


def test_energy_needs_two_leg_samples_and_saturation_none():
    poses, legs = straight_walk(0.5)
    assert math.isnan(walk_of(poses, [], [0.0, 0.5]).cost_of_transport)
    no_legs = walk_of(poses, [], [0.0, 0.5])
    assert no_legs.saturated_share == 0.0 and math.isnan(no_legs.peak_torque_nm)
    assert math.isnan(walk_of(poses, legs[:1], [0.0, 0.5]).cost_of_transport)  # one sample: no interval
    two = walk_of(poses, [legs[0], legs[-1]], [0.0, 0.5])
    assert two.cost_of_transport == pytest.approx(12.0 * 0.5 / (MASS * 9.81 * 0.025), rel=1e-9)


def test_standing_still_or_drifting_backwards_has_no_cost_of_transport_and_no_heading_rate():
    for speed in (0.0, -0.05):
        poses, legs = straight_walk(0.5, speed)
        measures = walk_of(poses, legs, [0.0, 0.5])
        assert math.isnan(measures.cost_of_transport), speed
        assert measures.heading_change_deg_per_m == math.inf and not measures.straight


def test_a_refused_point_s_row_is_nothing_but_its_prediction():
    row = refused_run(50.0, 2.0, RADIUS, "refused")
    angle = math.radians(50.0)
    assert row.steps == 0 and row.straight is False
    assert row.predicted_step_m == cycloid_half_step(RADIUS, angle)
    assert row.nominal_speed_m_per_s == pytest.approx(cycloid_half_step(RADIUS, angle) * 2.0 / angle, rel=1e-12)
    assert all(math.isnan(getattr(row, name)) for name in ("distance_per_step_m", "apex_m", "lambda_m",
                                                            "average_speed_m_per_s", "cost_of_transport"))


@pytest.mark.parametrize("figure, shown", [(0.1245, "12"), (0.1255, "13")])  # either side of a half
def test_the_judgements_say_their_figures(figure, shown):
    poses, legs, boundaries = irregular_walk()
    walking = replace(walk_of(poses, legs, boundaries), saturated_share=0.0)
    saturated = replace(walking, saturated_share=figure)
    assert judge(saturated) == (EXCEEDS_MOTOR, f"at the peak torque {shown} % of the time")
    slow_swing = replace(walking, average_speed_m_per_s=figure * walking.nominal_speed_m_per_s)
    assert judge(slow_swing) == (EXCEEDS_MOTOR, f"the swing keeps {shown} % of the nominal speed")
    step = {"12": 0.0124995, "13": 0.0125005}[shown]
    slipping = replace(walking, distance_per_step_m=step, average_speed_m_per_s=walking.nominal_speed_m_per_s)
    assert judge(slipping) == (TOO_SLOW, f"steps of {shown} mm (slipping)")


def test_the_judgement_s_defaults_are_the_documented_ones():
    assert JUDGEMENT.saturation_margin_nm == 0.05 and JUDGEMENT.max_heading_change_deg_per_m == 5.0
    assert JUDGEMENT.min_distance_for_heading_m == 0.05 and JUDGEMENT.max_saturated_share == 0.05


def test_a_heading_rate_needs_more_than_the_shortest_distance_and_at_its_limit_is_straight():
    poses, legs = straight_walk(0.5, 0.1)  # exactly 0.05 m: no heading rate
    assert poses[-1].x - poses[0].x == JUDGEMENT.min_distance_for_heading_m
    assert walk_of(poses, legs, [0.0, 0.5]).heading_change_deg_per_m == math.inf
    turning = [replace(pose, yaw=0.001 * pose.time) for pose in straight_walk(1.0, 0.1)[0]]
    rate = walk_of(turning, legs, [0.0, 1.0]).heading_change_deg_per_m
    at_limit = walk_of(turning, legs, [0.0, 1.0], replace(JUDGEMENT, max_heading_change_deg_per_m=rate))
    assert at_limit.straight
    beyond = walk_of(turning, legs, [0.0, 1.0], replace(JUDGEMENT, max_heading_change_deg_per_m=rate * (1.0 - 1e-12)))
    assert not beyond.straight


def test_a_walk_is_read_a_quarter_step_past_its_last_boundary_from_any_start():
    assert measured_until([0.4, 1.2, 2.0]) == pytest.approx(2.2)


def test_the_grid_keys_round_to_a_thousandth_of_a_degree_and_a_ten_thousandth_of_a_rad_per_s():
    assert grid_key(60.00049, 1.000049) == (60.0, 1.0)
    assert grid_key(60.0006, 1.00006) == (60.001, 1.0001)
    assert grid_key(60.0104, 1.00104) == (60.01, 1.001)


def test_the_study_s_core_imports_no_rclpy():
    code = "import sys, clhero_harness.gait_study; sys.exit('rclpy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_a_table_round_trip_keeps_both_senses_of_straight(tmp_path):
    from clhero_harness.gait_study import StudyTable

    poses, legs, boundaries = irregular_walk()
    walked = walk_of(poses, legs, boundaries)
    table = StudyTable(tmp_path / "deep" / "er" / "study.csv")  # its folders made
    table.add(replace(walked, straight=True))
    table.add(replace(walked, ground_velocity_rad_per_s=2.0, straight=False))
    loaded = StudyTable(tmp_path / "deep" / "er" / "study.csv").load()
    assert sorted(row.straight for row in loaded.rows.values()) == [False, True]


def test_table_5_11_s_figures_and_a_loaded_row_at_its_point():
    from clhero_harness.gait_study import THESIS_TABLE_5_11, WALKS, table_5_11_comparison

    assert THESIS_TABLE_5_11 == {"ground_angle_deg": 45.0, "ground_velocity_rad_per_s": 1.0,
                                 "distance_per_step_pct": 13.34041, "apex_pct": 2.28899, "lambda_pct": 0.69027}
    poses, legs, boundaries = irregular_walk()
    walked = replace(walk_of(poses, legs, boundaries), ground_angle_deg=45.0, ground_velocity_rad_per_s=1.0,
                     outcome="".join(["wa", "lks"]), predicted_step_m=0.125, distance_per_step_m=0.120)
    smaller = replace(walked, ground_angle_deg=40.0, outcome=WALKS, distance_per_step_m=0.125)
    comparison = table_5_11_comparison([smaller, walked])  # a row of another point first, an outcome read back
    assert comparison["mujoco_step_vs_eq_9_13_pct"] == pytest.approx(-4.0)  # shorter than predicted


def test_equal_values_are_not_increasing():
    from clhero_harness.gait_study import _increasing

    assert _increasing([1.0, 2.0]) and not _increasing([1.0, 1.0]) and not _increasing([2.0, 1.0])


def trend_rows(highest_apex_m: float = 0.1567) -> list:
    """Three sweeps at 1 and 2 rad/s, one lone run at 0.5 rad/s; outcomes as read back from a table."""
    step = {45.0: 0.12, 50.0: 0.13, 60.0: 0.16}
    lambda_m = {45.0: 0.005, 50.0: 0.007, 60.0: 0.0549}  # 54.9 mm: a figure a scale 0.1 % off shows
    apex = {45.0: 0.150, 50.0: 0.153, 60.0: highest_apex_m}
    speed_factor = {0.5: 0.6, 1.0: 1.0, 2.0: 1.8}
    points = [(45.0, 0.5)] + [(angle, velocity) for angle in step for velocity in (1.0, 2.0)]
    base = refused_run(45.0, 1.0, RADIUS, "")
    return [replace(base, ground_angle_deg=angle, ground_velocity_rad_per_s=velocity, outcome="".join(["wa", "lks"]),
                    distance_per_step_m=step[angle], lambda_m=lambda_m[angle], apex_m=apex[angle],
                    average_speed_m_per_s=step[angle] * speed_factor[velocity]) for angle, velocity in points]


# Spreads whose percentage rounds the other way at 0.99 and at 1.01 of it.
@pytest.mark.parametrize("highest_apex_m, shown", [(0.1567, "156.7 mm, within 2.6"), (0.156, "156.0 mm, within 2.2")])
def test_the_trends_evidence_lists_each_series_in_order_and_the_apexes_spread(highest_apex_m, shown):
    from clhero_harness.gait_study import thesis_trends

    evidence = {trend.statement: (trend.holds, trend.evidence) for trend in thesis_trends(trend_rows(highest_apex_m))}
    assert evidence["distance per step grows with the ground sweep angle"] == (
        True, "1: 120.0, 130.0, 160.0 mm; 2: 120.0, 130.0, 160.0 mm")  # the lone 0.5 rad/s run: no series
    assert evidence["Lambda grows with the ground sweep angle"] == (True, "1: 5.0, 7.0, 54.9 mm; 2: 5.0, 7.0, 54.9 mm")
    assert evidence["distance per time grows with the ground velocity"] == (
        True, "45: 72.0, 120.0, 216.0 mm/s; 50: 130.0, 234.0 mm/s; 60: 160.0, 288.0 mm/s")
    assert evidence["the apex is about the same in every run (thesis: within 2.3 %)"] == (
        True, f"150.0-{shown} % of their mean")


def test_one_walking_run_says_nothing_of_the_apex():
    from clhero_harness.gait_study import thesis_trends

    trends = thesis_trends(trend_rows()[:1])
    assert trends[-1].holds is None and trends[-1].evidence == "too few walking runs"


@pytest.mark.parametrize("header", ["a,b", "zeta,eta"])  # before and after the study's columns in order
def test_a_table_of_other_columns_is_refused_whatever_they_are(tmp_path, header):
    from clhero_harness.gait_study import StudyTable

    (tmp_path / "study.csv").write_text(f"{header}\n1,2\n")
    with pytest.raises(ValueError, match="is not a gait study table"):
        StudyTable(tmp_path / "study.csv").load()
