"""The gait study's core (no ROS): per-step measures, the outcome rules, the CSV and its resume,
the thesis' trends."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from clhero_core.robot_geometry import MAX_LEG_VELOCITY
from clhero_harness.gait_study import (EXCEEDS_MOTOR, FALLS, TOO_SLOW, WALKS, Judgement, StudyTable, judge,
    measure_walk, refused_run, table_5_11_comparison, thesis_trends)
from clhero_harness.sim_session import LegSample, PoseSample

RADIUS = 0.08
MASS = 6.2
ANGLE_DEG, VELOCITY = 60.0, 1.0
PHASE_S = math.radians(ANGLE_DEG) / VELOCITY  # 1.047 s
PREDICTED = RADIUS * (math.radians(ANGLE_DEG) + 2.0 * math.sin(math.radians(ANGLE_DEG) / 2.0))  # eq. 9.13


def synthetic_walk(step_m: float = 0.16, apex_m: float = 0.157, low_m: float = 0.147, steps: int = 4,
                   torque: float = 2.0, velocity: float = 3.0, yaw_rate: float = 0.0, pitch: float = 0.0,
                   rate_hz: float = 200.0):
    """A walk along +x at constant speed, its height a cosine between `low_m` at each phase
    boundary and `apex_m` mid-step; every leg at `torque` and `velocity` (power 6 |t v|)."""
    samples = int(steps * PHASE_S * rate_hz)
    poses, legs = [], []
    for index in range(samples + 1):
        time = index / rate_hz
        phase = (time % PHASE_S) / PHASE_S
        z = low_m + (apex_m - low_m) * 0.5 * (1.0 - math.cos(2.0 * math.pi * phase))
        poses.append(PoseSample(time, step_m * time / PHASE_S, 0.0, z, 0.0, pitch, yaw_rate * time))
        legs.append(LegSample(time, (0.0,) * 6, (velocity,) * 6, (torque,) * 6))
    boundaries = [index * PHASE_S for index in range(steps + 1)]
    return poses, legs, boundaries


def test_a_steady_walk_measures_its_step_apex_lambda_speed_and_energy():
    poses, legs, boundaries = synthetic_walk()
    measures = measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS)
    assert measures.outcome == WALKS and measures.steps == 4
    assert measures.distance_per_step_m == pytest.approx(0.16, rel=1e-3)
    assert measures.predicted_step_m == pytest.approx(PREDICTED)
    assert measures.apex_m == pytest.approx(0.157, abs=2e-5)
    assert measures.lambda_m == pytest.approx(0.010, abs=5e-5)
    assert measures.average_speed_m_per_s == pytest.approx(0.16 / PHASE_S, rel=1e-3)
    # energy = 6 legs x 2 N m x 3 rad/s x the walk's duration; over weight x distance
    assert measures.cost_of_transport == pytest.approx(36.0 * 4 * PHASE_S / (MASS * 9.81 * 0.64), rel=2e-3)
    assert measures.peak_torque_nm == pytest.approx(2.0) and measures.rms_torque_nm == pytest.approx(2.0)
    assert measures.straight and measures.air_velocity_rad_per_s == pytest.approx(5.0)


def test_lambda_is_measured_at_the_transitions_even_when_the_phase_entries_come_late():
    poses, legs, boundaries = synthetic_walk(steps=6)
    # the pattern saw its legs arrive 0.15 s of sim time after the transition (a loaded machine):
    # the height there is already 3 mm up the next hump, the trough is still the transition
    late = [boundary + 0.15 for boundary in boundaries[1:5]]
    measures = measure_walk(ANGLE_DEG, VELOCITY, poses, legs, late, MASS, RADIUS)
    assert measures.lambda_m == pytest.approx(0.010, abs=5e-5)
    assert measures.apex_m == pytest.approx(0.157, abs=2e-5)
    assert measures.distance_per_step_m == pytest.approx(0.16, rel=5e-3)


def test_steps_are_measured_between_the_boundaries_not_over_the_whole_record():
    poses, legs, boundaries = synthetic_walk(steps=6)
    # after the counted steps the robot stops, tips over and its drives strain: none of it counts
    end = poses[-1]
    poses += [replace(end, time=end.time + 0.1 * index, pitch=math.radians(60.0)) for index in range(1, 20)]
    legs += [LegSample(end.time + 0.1 * index, (0.0,) * 6, (0.0,) * 6, (7.0,) * 6) for index in range(1, 20)]
    measures = measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries[1:4], MASS, RADIUS)
    assert measures.steps == 2 and measures.distance_per_step_m == pytest.approx(0.16, rel=5e-3)
    assert measures.outcome == WALKS and measures.max_tilt_deg == pytest.approx(0.0)
    assert measures.average_speed_m_per_s == pytest.approx(0.16 / PHASE_S, rel=5e-3)
    assert measures.peak_torque_nm == pytest.approx(2.0)


def test_energy_counts_braking_work_too():
    """The drives do not regenerate: negative torque x velocity costs energy as positive does."""
    poses, legs, boundaries = synthetic_walk(torque=-2.0)
    assert measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS).cost_of_transport == \
        pytest.approx(36.0 * 4 * PHASE_S / (MASS * 9.81 * 0.64), rel=2e-3)


def test_the_outcome_rules():
    poses, legs, boundaries = synthetic_walk()
    walking = measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS)
    assert judge(walking) == (WALKS, "")
    assert judge(replace(walking, max_tilt_deg=50.0))[0] == FALLS
    assert judge(replace(walking, air_velocity_rad_per_s=40.0))[0] == EXCEEDS_MOTOR
    assert judge(replace(walking, saturated_share=0.2))[0] == EXCEEDS_MOTOR
    # the phases last twice their time: the swing cannot keep up
    slow_swing = replace(walking, average_speed_m_per_s=0.45 * walking.nominal_speed_m_per_s)
    assert judge(slow_swing) == (EXCEEDS_MOTOR, "the swing keeps 45 % of the nominal speed")
    assert judge(replace(walking, average_speed_m_per_s=0.55 * walking.nominal_speed_m_per_s))[0] == WALKS
    crawling = replace(walking, average_speed_m_per_s=0.01, nominal_speed_m_per_s=0.015)
    assert judge(crawling)[0] == TOO_SLOW
    assert judge(replace(walking, distance_per_step_m=0.3 * PREDICTED))[0] == TOO_SLOW
    turning = replace(walking, straight=False, heading_change_deg_per_m=9.0)
    assert judge(turning) == (WALKS, "turns 9.0 deg/m")


def test_every_judgement_limit_just_inside_and_just_outside():
    poses, legs, boundaries = synthetic_walk()
    walking = measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS)
    limits = Judgement()
    tilt_limit_deg = math.degrees(limits.max_tilt_rad)
    assert judge(replace(walking, max_tilt_deg=tilt_limit_deg))[0] == WALKS  # at the limit: still walking
    assert judge(replace(walking, max_tilt_deg=tilt_limit_deg + 0.01)) == (FALLS, "tilted 45 deg")
    assert judge(replace(walking, air_velocity_rad_per_s=MAX_LEG_VELOCITY))[0] == WALKS
    assert judge(replace(walking, air_velocity_rad_per_s=MAX_LEG_VELOCITY + 0.01))[0] == EXCEEDS_MOTOR
    assert judge(replace(walking, saturated_share=limits.max_saturated_share))[0] == WALKS
    assert judge(replace(walking, saturated_share=limits.max_saturated_share + 0.001))[0] == EXCEEDS_MOTOR
    nominal = walking.nominal_speed_m_per_s
    assert judge(replace(walking, average_speed_m_per_s=limits.min_timing_share * nominal))[0] == WALKS
    assert judge(replace(walking, average_speed_m_per_s=limits.min_timing_share * nominal * 0.999))[0] == \
        EXCEEDS_MOTOR
    slow = replace(walking, nominal_speed_m_per_s=limits.min_speed_m_per_s)
    assert judge(replace(slow, average_speed_m_per_s=limits.min_speed_m_per_s))[0] == WALKS
    assert judge(replace(slow, average_speed_m_per_s=limits.min_speed_m_per_s * 0.999))[0] == TOO_SLOW
    step = walking.predicted_step_m * limits.min_step_share
    assert judge(replace(walking, distance_per_step_m=step))[0] == WALKS
    assert judge(replace(walking, distance_per_step_m=step * 0.999))[0] == TOO_SLOW


def test_tilting_past_the_limit_is_a_fall_and_turning_is_not_straight():
    poses, legs, boundaries = synthetic_walk(pitch=math.radians(50.0))
    assert measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS).outcome == FALLS
    poses, legs, boundaries = synthetic_walk(yaw_rate=math.radians(2.0))  # 2 deg/s over 0.153 m/s
    measures = measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS)
    assert not measures.straight
    assert measures.heading_change_deg_per_m == pytest.approx(2.0 * PHASE_S / 0.16, rel=0.01)


def test_a_refused_point_keeps_its_prediction_and_reason():
    row = refused_run(30.0, 5.0, RADIUS, "refused (11): air_velocity")
    assert row.outcome == EXCEEDS_MOTOR and row.air_velocity_rad_per_s == pytest.approx(55.0)
    assert math.isnan(row.distance_per_step_m) and row.note == "refused (11): air_velocity"


def test_the_table_is_rewritten_whole_and_resumes(tmp_path):
    poses, legs, boundaries = synthetic_walk()
    first = measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS)
    second = refused_run(30.0, 5.0, RADIUS, "refused, with a comma")
    table = StudyTable(tmp_path / "study" / "gait_study.csv")
    table.add(first)
    table.add(second)
    assert not list((tmp_path / "study").glob("*.tmp*"))  # written through a temporary file
    again = StudyTable(table.path).load()
    assert set(again.rows) == {(60.0, 1.0), (30.0, 5.0)}
    restored = again.rows[(60.0, 1.0)]
    assert restored.distance_per_step_m == pytest.approx(first.distance_per_step_m, rel=1e-5)
    assert restored.straight is True and again.rows[(30.0, 5.0)].note == "refused, with a comma"
    assert again.missing([(30.0, 5.0), (45.0, 1.0), (60.0, 1.0), (60.0, 2.0)]) == [(45.0, 1.0), (60.0, 2.0)]


def test_a_foreign_csv_is_refused_not_overwritten(tmp_path):
    path = tmp_path / "gait_study.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a gait study table"):
        StudyTable(path).load()
    assert path.read_text() == "a,b\n1,2\n"


def grid_rows(step_by_angle: dict, speed_by_velocity: dict, lambda_by_angle: dict, apex: float = 0.157):
    poses, legs, boundaries = synthetic_walk()
    base = measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS)
    return [replace(base, ground_angle_deg=angle, ground_velocity_rad_per_s=velocity,
                    distance_per_step_m=step_by_angle[angle], lambda_m=lambda_by_angle[angle],
                    average_speed_m_per_s=speed_by_velocity[velocity] * step_by_angle[angle], apex_m=apex)
            for angle in step_by_angle for velocity in speed_by_velocity]


def test_the_thesis_trends_hold_on_a_grid_that_shows_them_and_fail_where_it_does_not():
    rows = grid_rows({45.0: 0.12, 60.0: 0.16}, {1.0: 1.0, 2.0: 1.8}, {45.0: 0.005, 60.0: 0.010})
    verdicts = {trend.statement: trend.holds for trend in thesis_trends(rows)}
    assert all(verdicts.values()), verdicts
    flat_lambda = grid_rows({45.0: 0.12, 60.0: 0.16}, {1.0: 1.0, 2.0: 1.8}, {45.0: 0.010, 60.0: 0.008})
    verdicts = {trend.statement: trend.holds for trend in thesis_trends(flat_lambda)}
    assert verdicts["Lambda grows with the ground sweep angle"] is False
    assert verdicts["distance per step grows with the ground sweep angle"] is True
    slower = grid_rows({45.0: 0.12, 60.0: 0.16}, {1.0: 1.0, 2.0: 0.9}, {45.0: 0.005, 60.0: 0.010})
    verdicts = {trend.statement: trend.holds for trend in thesis_trends(slower)}
    assert verdicts["distance per time grows with the ground velocity"] is False
    uneven_apex = grid_rows({45.0: 0.12}, {1.0: 1.0, 2.0: 1.8}, {45.0: 0.005})
    uneven_apex[1] = replace(uneven_apex[1], apex_m=0.140)
    verdicts = {trend.statement: trend.holds for trend in thesis_trends(uneven_apex)}
    assert verdicts["the apex is about the same in every run (thesis: within 2.3 %)"] is False
    # one angle only: nothing to say about the angle's relations
    assert verdicts["distance per step grows with the ground sweep angle"] is None
    walking_only = [replace(row, outcome=EXCEEDS_MOTOR) for row in rows]
    assert all(trend.holds is None for trend in thesis_trends(walking_only))


def test_table_5_11_is_set_against_the_step_at_its_point():
    poses, legs, boundaries = synthetic_walk()
    walked = replace(measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries, MASS, RADIUS), ground_angle_deg=45.0,
                     predicted_step_m=0.125, distance_per_step_m=0.130)
    comparison = table_5_11_comparison([walked])
    assert comparison["mujoco_step_vs_eq_9_13_pct"] == pytest.approx(4.0)
    assert comparison["thesis"]["distance_per_step_pct"] == pytest.approx(13.34041)
    assert table_5_11_comparison([replace(walked, ground_angle_deg=60.0)]) is None
    assert table_5_11_comparison([replace(walked, outcome=FALLS)]) is None


def test_a_walk_without_a_whole_step_on_record_is_too_slow_not_an_error():
    poses, legs, boundaries = synthetic_walk()
    assert measure_walk(ANGLE_DEG, VELOCITY, [], legs, boundaries, MASS, RADIUS).outcome == TOO_SLOW
    assert measure_walk(ANGLE_DEG, VELOCITY, poses, legs, boundaries[:1], MASS, RADIUS).note == "no whole step recorded"


def test_the_command_refuses_a_foreign_csv_even_to_start_afresh(tmp_path, capsys):
    from clhero_harness import gait_study_runner

    (tmp_path / "gait_study.csv").write_text("a,b\n1,2\n")
    for extra in ([], ["--fresh"]):
        with pytest.raises(SystemExit) as refused:
            gait_study_runner.main(["--output", str(tmp_path), "--angles", "60", "--velocities", "1", *extra])
        assert refused.value.code == 2 and "is not a gait study table" in capsys.readouterr().err
    assert (tmp_path / "gait_study.csv").read_text() == "a,b\n1,2\n"


def test_a_walk_is_measured_up_to_a_quarter_step_after_its_last_boundary():
    from clhero_harness.gait_study import measured_until

    assert measured_until([10.0, 11.0, 12.0, 13.0]) == pytest.approx(13.25)  # steps of 1 s
    assert measured_until([10.0, 12.0]) == pytest.approx(12.5)
    assert measured_until([7.0]) == 7.0 and measured_until([]) == -math.inf
