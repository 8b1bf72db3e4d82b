"""The test bench's pieces without a ROS graph: the simulated belt motor (set-points acting at
their capture's time plus the delay, awaited in lockstep, silence, limits), motion capture's
latency and noise, pairing the two trackables of a frame, the log's belt column and its atomic
file, and the trials' maths (the travel on the belt, the errors of an odometry against it)."""

from __future__ import annotations

import dataclasses
import math
import threading
import time

import numpy as np
import pytest

from clhero_sim_control.mocap import Capture, MocapSettings, MocapStream
from clhero_sim_control.terrain import TreadmillWorld, parse_world
from clhero_sim_control.treadmill import Treadmill, TreadmillSettings
from clhero_test_bench.bench_log import BeltAtCapture, LogFile, SpeedOverWindow
from clhero_test_bench.centring import CapturePairing, TrackedPose
from clhero_test_bench.trials import BeltRun, Sample, TravelTrack, belt_run, path_errors, path_length, trial_errors

WORLD = TreadmillWorld()
DELAY = 0.02


def treadmill(lockstep: bool = False, expected: bool = False, timeout: float = 0.5) -> Treadmill:
    return Treadmill(WORLD, TreadmillSettings(timeout, DELAY, lockstep, expected))


# ------------------------------------------------------------------ the simulated belt
def test_a_set_point_acts_its_delay_after_its_capture_and_the_belt_ramps_to_it():
    belt = treadmill()
    assert belt.set_point(0.5, capture_stamp=1.0, now=1.005) == ""
    assert belt.speed(1.0199) == 0.0 and belt.target == 0.0  # not yet due
    assert belt.speed(1.02) == pytest.approx(2.0 * 0.0001) and belt.target == 0.5  # due: the ramp starts
    assert belt.speed(1.12) == pytest.approx(2.0 * (1.12 - 1.0199))  # 2 m/s^2 (the world's motor)
    assert belt.speed(1.5) == pytest.approx(0.5)


def test_running_free_a_late_set_point_acts_at_once_and_in_lockstep_at_its_time():
    free = treadmill()
    free.set_point(0.4, capture_stamp=1.0, now=2.0)  # its due time 1.02 has passed
    free.speed(2.0)
    assert free.target == 0.4
    stepped = treadmill(lockstep=True)
    stepped.set_point(0.4, capture_stamp=1.0, now=0.5)
    stepped.speed(1.0199)
    assert stepped.target == 0.0
    stepped.speed(1.02)
    assert stepped.target == 0.4


@pytest.mark.parametrize("speed, ok", [(0.0, True), (2.0, True), (2.0001, False), (-0.0001, False),
                                       (math.nan, False)])
def test_set_points_outside_the_belt_s_range_are_refused_and_change_nothing(speed, ok):
    belt = treadmill()
    why = belt.set_point(speed, 1.0, 1.0)
    assert (why == "") == ok
    belt.speed(1.1)
    assert belt.target == (speed if ok else 0.0)


def test_a_silent_set_point_stops_the_belt_just_past_its_timeout():
    belt = treadmill(timeout=0.5)
    belt.set_point(1.0, 1.0, 1.0)
    belt.speed(1.02)
    assert belt.speed(1.52) > 0.0 and not belt.silent  # at exactly the timeout after 1.02: fresh
    assert belt.target == 1.0
    belt.speed(1.5201)
    assert belt.silent and belt.target == 0.0
    belt.set_point(0.3, 1.6, 1.6)  # heard again: obeyed again
    belt.speed(1.62)
    assert not belt.silent and belt.target == 0.3


def test_in_lockstep_a_capture_s_set_point_is_owed_until_it_comes():
    belt = treadmill(lockstep=True, expected=True)
    belt.captured(1.0)
    belt.captured(1.01)
    assert belt.owed_before(1.0199) is None  # not due before 1.02
    assert belt.owed_before(1.02) == 1.0
    assert belt.await_set_points(1.02, 0.01) is False
    threading.Timer(0.05, lambda: belt.set_point(0.2, 1.0, 1.01)).start()
    started = time.monotonic()
    assert belt.await_set_points(1.025, 2.0) is True  # woken by the set-point, not the timeout
    assert time.monotonic() - started < 1.0
    assert belt.owed_before(1.03) == 1.01
    belt.give_up()
    assert belt.owed_before(10.0) is None and not belt.answered
    belt.captured(2.0)
    assert belt.owed_before(10.0) is None  # not waited for until it answers again
    belt.set_point(0.1, 2.0, 2.0)
    belt.captured(2.01)
    assert belt.owed_before(10.0) == 2.01


def test_without_lockstep_or_before_bench_control_is_expected_nothing_is_owed():
    for belt in (treadmill(lockstep=False, expected=True), treadmill(lockstep=True, expected=False)):
        belt.captured(1.0)
        assert belt.owed_before(10.0) is None


def test_the_treadmill_world_s_spec_and_limits():
    world = parse_world("treadmill:max_speed_mps=1.5,strip_length_m=40")
    assert (world.max_speed_mps, world.strip_length_m, world.walking_length_m) == (1.5, 40.0, 2.0)
    with pytest.raises(ValueError, match="strip_length_m"):
        parse_world("treadmill:strip_length_m=9.9")
    assert world.ground_height(0.0, 0.5) == pytest.approx(0.01) and world.ground_height(0.0, 0.5001) == 0.0


# ------------------------------------------------------------------ motion capture
def test_captures_come_their_latency_late_in_order_with_their_capture_stamp():
    stream = MocapStream(MocapSettings(latency_s=0.005))
    stream.capture([Capture("a", 1.0, (0, 0, 0), (0, 0, 0, 1)), Capture("b", 1.0, (0, 0, 0), (0, 0, 0, 1))])
    stream.capture([Capture("a", 1.01, (0, 0, 0), (0, 0, 0, 1))])
    assert stream.delivered(1.0049) == []
    assert [(c.tracker, c.stamp) for c in stream.delivered(1.005)] == [("a", 1.0), ("b", 1.0)]
    assert [(c.tracker, c.stamp) for c in stream.delivered(2.0)] == [("a", 1.01)]


def test_the_capture_noise_has_its_documented_size_and_the_same_seed_gives_the_same_noise():
    settings = MocapSettings(position_noise_m=0.0002, angle_noise_rad=0.001, seed=7)
    first, second = MocapStream(settings), MocapStream(settings)
    captures = [first.noisy("r", 0.0, (1.0, 2.0, 0.1), (0.0, 0.0, 0.0, 1.0)) for _ in range(4000)]
    again = [second.noisy("r", 0.0, (1.0, 2.0, 0.1), (0.0, 0.0, 0.0, 1.0)) for _ in range(4000)]
    assert captures == again
    offsets = np.array([c.position for c in captures]) - (1.0, 2.0, 0.1)
    assert offsets.std(axis=0) == pytest.approx([0.0002] * 3, rel=0.05)
    angles = np.array([2.0 * math.acos(min(1.0, abs(c.orientation[3]))) for c in captures])
    assert np.sqrt(np.mean(angles ** 2)) == pytest.approx(0.001, rel=0.05)
    norms = [math.sqrt(sum(v * v for v in c.orientation)) for c in captures]
    assert max(abs(n - 1.0) for n in norms) < 1e-9
    assert MocapStream(MocapSettings(seed=8)).noisy("r", 0.0, (1.0, 2.0, 0.1), (0, 0, 0, 1)) != captures[0]


# ------------------------------------------------------------------ pairing a frame's two trackables
def pose(stamp: float, x: float = 0.0) -> TrackedPose:
    return TrackedPose((x, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), stamp)


@pytest.mark.parametrize("bench_first", [True, False])
def test_a_frame_s_two_poses_pair_whichever_comes_first(bench_first):
    pairing = CapturePairing(0.002)
    robot, bench = pose(1.0, 0.3), pose(1.0)
    if bench_first:
        assert pairing.bench(bench) == []
        pairs = pairing.robot(robot)
    else:
        assert pairing.robot(robot) == []
        pairs = pairing.bench(bench)
    assert pairs == [(robot, bench)]


def test_a_robot_pose_waits_for_a_bench_pose_within_the_tolerance_and_takes_the_nearest():
    pairing = CapturePairing(0.002)
    pairing.bench(pose(0.99))
    assert pairing.robot(pose(1.0)) == []  # 10 ms older than it: another frame's
    assert pairing.bench(pose(0.998)) == [(pose(1.0), pose(0.998))]  # exactly the tolerance before: this frame's
    pairing.bench(pose(1.0101))
    assert pairing.robot(pose(1.01)) == [(pose(1.01), pose(1.0101))]


# ------------------------------------------------------------------ the log
def test_the_log_s_belt_speed_is_the_belt_s_at_the_capture_whatever_comes_first():
    belt = BeltAtCapture()
    assert belt.belt(1.0, 0.1) == []
    belt.frame(1.005, ("a",))
    belt.frame(1.02, ("b",))
    assert belt.belt(1.01, 0.2) == [(("a",), pytest.approx(0.15))]  # halfway between the two states
    assert belt.rest() == [(("b",), 0.2)]


def test_a_speed_over_a_window_and_a_log_file_that_is_whole_or_not_there(tmp_path):
    speed = SpeedOverWindow(0.1)
    assert speed.add(0.0, 0.0) is None
    assert speed.add(0.05, 0.01) == pytest.approx(0.2)
    assert speed.add(0.05, 0.5) is None  # repeated
    assert speed.add(0.15, 0.03) == pytest.approx((0.03 - 0.01) / 0.1)  # the window slid past the first
    log = LogFile(tmp_path / "bench.txt", "# header\n")
    log.write((1.0, 2.5))
    assert not log.path.exists() and log.partial.exists()
    log.finish()
    assert log.path.read_text() == "# header\n1.000000 2.500000\n" and not log.partial.exists()
    log.finish()  # again: nothing


# ------------------------------------------------------------------ the trials' maths
def test_the_belt_s_run_is_the_integral_of_its_speed():
    states = [(0.0, 0.0), (1.0, 0.2), (2.0, 0.2)]
    assert belt_run(states, 1.0) == pytest.approx(0.1)
    assert belt_run(states, 1.5) == pytest.approx(0.2)
    assert belt_run(states, 3.0) == pytest.approx(0.5)  # the last speed held
    assert belt_run(states, 0.5) == pytest.approx(0.025)


def test_a_trial_s_travel_is_the_captured_displacement_plus_the_belt_s_run():
    """A robot walking 0.15 m/s on a belt that carries it back at 0.1 m/s: captured, it creeps at
    0.05 m/s; it walked 0.15 m/s. An odometry 10 % long is 10 % off, its largest error at the end."""
    captures = [Sample(t / 100.0, 0.05 * t / 100.0, 0.0, 0.0) for t in range(0, 1001)]
    belt = [(t / 10.0, 0.1) for t in range(0, 101)]
    estimates = [Sample(t / 50.0, 1.1 * 0.15 * t / 50.0, 0.0, 0.0) for t in range(0, 501)]
    errors = trial_errors(estimates, captures, BeltRun(belt), 0.0, 10.0)
    by_travel = trial_errors(estimates, captures, TravelTrack([(t, 0.1 * t) for t, _ in belt]), 0.0, 10.0)
    assert (by_travel.capture_distance_m, by_travel.mse_m2) == pytest.approx((errors.capture_distance_m, errors.mse_m2))
    assert errors.capture_distance_m == pytest.approx(1.5)
    assert errors.odometry_distance_m == pytest.approx(1.65)
    assert errors.distance_error_percent == pytest.approx(10.0)
    assert errors.final_error_m == pytest.approx(0.15) and errors.max_error_m == pytest.approx(0.15)
    assert errors.mse_m2 == pytest.approx(np.mean([(0.015 * t / 50.0) ** 2 for t in range(0, 501)]))
    with pytest.raises(ValueError, match="two estimates"):
        trial_errors(estimates, captures, BeltRun(belt), 3.0, 3.01)


def test_a_capture_after_the_trial_s_end_does_not_reach_into_it():
    """The robot put back on the centre just after a trial: the first capture of the new place
    comes a few milliseconds after the trial's last estimate and must not bend it."""
    captures = [Sample(t / 120.0, 0.15 * t / 120.0, 0.0, 0.0) for t in range(0, 1201)]
    estimates = [Sample(t / 50.0, 0.15 * t / 50.0, 0.0, 0.0) for t in range(0, 501)]
    put_back = [Sample(10.0 + 0.5 / 120.0 + t / 120.0, 0.0, 0.0, 0.0) for t in range(0, 60)]
    alone = trial_errors(estimates, captures, BeltRun([(0.0, 0.0)]), 0.0, 10.0)
    followed = trial_errors(estimates, captures[:-1] + put_back, BeltRun([(0.0, 0.0)]), 0.0, 10.0)
    assert alone.capture_distance_m == pytest.approx(1.5)
    assert followed.capture_distance_m == pytest.approx(1.5, abs=0.15 / 120.0)
    assert followed.final_error_m < 0.15 / 120.0 + 1e-9


def test_a_heading_turns_the_travel_and_a_path_s_length_ignores_the_capture_noise():
    heading = math.radians(30.0)
    captures = [Sample(t / 10.0, 0.1 * t / 10.0 * math.cos(heading), 0.1 * t / 10.0 * math.sin(heading), heading)
                for t in range(0, 101)]
    estimates = [Sample(t / 10.0, c.x, c.y, heading) for t, c in enumerate(captures)]
    assert trial_errors(estimates, captures, BeltRun([(0.0, 0.0)]), 0.0, 10.0).capture_distance_m == pytest.approx(1.0)
    random = np.random.default_rng(1)
    noisy = [Sample(t / 120.0, t / 1200.0 + random.normal(0, 0.0002), random.normal(0, 0.0002)) for t in range(1201)]
    assert path_length(noisy) == pytest.approx(1.0, abs=0.01)
    circuit = path_errors([Sample(0.0, 0.0, 0.0), Sample(1.0, 1.0, 0.1, 0.2)],
                          [Sample(0.0, 0.0, 0.0), Sample(1.0, 1.0, 0.0, 0.0)], 0.0, 1.0)
    assert circuit.final_position_error_m == pytest.approx(0.1) and circuit.final_yaw_error_rad == pytest.approx(0.2)
    assert circuit.final_error_percent == pytest.approx(10.0)


# ------------------------------------------------------------------ the trials' measures, edge by edge
def test_a_track_holds_its_ends_and_interpolates_position_and_heading_between_across_pi():
    from clhero_test_bench.trials import interpolated
    samples = [Sample(1.0, 0.0, 0.0, 3.0), Sample(2.0, 1.0, 2.0, -3.0), Sample(4.0, 3.0, -2.0, -2.0),
               Sample(4.0, 5.0, 5.0, 0.5)]
    assert interpolated(samples, 0.5) == samples[0] and interpolated(samples, 9.0) == samples[-1]
    middle = interpolated(samples, 1.5)  # across +-pi: the short way, through pi
    assert (middle.time, middle.x, middle.y) == pytest.approx((1.5, 0.5, 1.0))
    assert math.remainder(middle.yaw - math.pi, 2.0 * math.pi) == pytest.approx(0.0, abs=1e-9)
    later = interpolated(samples, 3.5)  # the third interval: its own two samples
    assert (later.x, later.y, later.yaw) == pytest.approx((2.5, -1.0, -2.25))
    assert interpolated(samples, 2.0).x == pytest.approx(1.0)
    assert Sample(0.0, 1.0, 2.0).yaw == 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        samples[0].x = 1.0


def test_the_belt_s_run_is_the_trapezoid_of_its_speeds_from_its_first_state_on():
    run = BeltRun([(10.0, 0.2), (11.0, 0.4), (12.0, 0.4), (12.0, 0.6), (13.0, 0.0)])
    assert run(9.0) == 0.0 and run(10.0) == 0.0
    assert run(10.5) == pytest.approx(0.5 * (0.2 + 0.3) * 0.5)  # the speed interpolated to 0.3 at 10.5 s
    assert run(11.0) == pytest.approx(0.3)
    assert run(12.0) == pytest.approx(0.7)
    assert run(12.5) == pytest.approx(0.7 + 0.5 * (0.6 + 0.3) * 0.5)  # after the step to 0.6 at 12 s
    assert run(14.0) == pytest.approx(0.7 + 0.3)  # the last speed (0) held after the last state
    assert BeltRun([(5.0, 0.5)])(7.0) == pytest.approx(1.0)  # one state: its speed held
    assert BeltRun([])(7.0) == 0.0


def test_the_belt_s_reported_travel_is_read_between_its_states_and_held_at_the_ends():
    track = TravelTrack([(10.0, 1.0), (11.0, 1.5), (13.0, 2.5), (13.0, 3.0), (14.0, 3.5)])
    assert track(9.0) == 1.0 and track(10.0) == 1.0
    assert track(10.5) == pytest.approx(1.25) and track(12.0) == pytest.approx(2.0)
    assert track(13.0) == pytest.approx(2.5) and track(13.5) == pytest.approx(3.25)
    assert track(20.0) == 3.5


def test_a_path_is_summed_over_samples_a_tenth_of_a_second_apart_and_ends_at_its_last():
    square = [Sample(0.0, 0.0, 0.0), Sample(0.05, 9.0, 9.0), Sample(0.1, 0.0, 1.0), Sample(0.2, 1.0, 1.0),
              Sample(0.25, 1.0, 1.5)]
    # 0.05 s after the first: skipped; 0.1 s after: kept (the edge counts); the last is always kept
    assert path_length(square) == pytest.approx(1.0 + 1.0 + 0.5)
    assert path_length([]) == 0.0 and path_length(square[:1]) == 0.0
    assert path_length([Sample(0.0, 0.0, 0.0), Sample(0.05, 0.0, 2.0)]) == pytest.approx(2.0)


def test_a_circuit_s_errors_are_its_last_estimate_s_against_the_capture_then():
    captures = [Sample(0.0, 0.0, 0.0, 3.1), Sample(1.0, 1.0, 0.0, 3.1), Sample(2.0, 2.0, 0.0, 3.1)]
    estimates = [Sample(0.0, 0.0, 0.0, 3.1), Sample(1.0, 1.0, 0.3, -3.1), Sample(2.0, 2.0, -0.1, -3.1)]
    errors = path_errors(estimates, captures, 0.0, 2.0)
    assert errors.final_position_error_m == pytest.approx(0.1) and errors.max_position_error_m == pytest.approx(0.3)
    assert errors.final_yaw_error_rad == pytest.approx(2.0 * math.pi - 6.2)  # across +-pi: 0.083 rad
    assert (errors.capture_length_m, errors.final_error_percent) == (pytest.approx(2.0), pytest.approx(5.0))
    assert path_errors(estimates[:2], captures[:2], 0.0, 1.0).final_position_error_m == pytest.approx(0.3)
    for few_estimates, few_captures in ((estimates[:1], captures), (estimates, captures[:1])):
        with pytest.raises(ValueError, match="estimates and captures"):
            path_errors(few_estimates, few_captures, 0.0, 2.0)


def test_a_trial_s_distance_error_is_the_odometry_s_either_way_of_the_capture():
    from clhero_test_bench.trials import TrialErrors
    short = TrialErrors(capture_distance_m=2.0, odometry_distance_m=1.9, mse_m2=0.0, max_error_m=0.0,
                        final_error_m=0.1, samples=2)
    assert short.distance_error_percent == pytest.approx(5.0)
    assert dataclasses.replace(short, odometry_distance_m=2.1).distance_error_percent == pytest.approx(5.0)
