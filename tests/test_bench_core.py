"""The test bench's plain core (clhero_test_bench; thesis ch. 11): the PID's sense, limits and
anti-windup, the belt's eq. 11.13 and calibration table, the ramp, the bench's frame and zones,
and the control's silence and zone stops, each limit just inside and just outside."""

from __future__ import annotations

import dataclasses
from dataclasses import replace
import math

import numpy as np
import pytest

from clhero_core.ramp import SpeedRamp
from clhero_test_bench.belt import (MAX_BELT_ACCELERATION, MAX_BELT_SPEED, MIN_DRIVER_DUTY, BeltDrive,
                                    DutyCalibration, motor_rpm)
from clhero_test_bench.bench_core import BenchControl, BenchSettings, BenchState
from clhero_test_bench.centring import CapturePairing, TrackedPose, Zone, position_on_bench, rotate_into
from clhero_test_bench.pid import OutputLimits, Pid, PidGains

LIMITS = OutputLimits(0.0, 1.0)


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def test_eq_11_13_the_motor_turns_763_94_rpm_at_the_bench_s_2_m_s():
    assert motor_rpm(2.0) == pytest.approx(763.94, abs=0.005)
    assert motor_rpm(-1.0) == pytest.approx(-381.97, abs=0.005)


# ------------------------------------------------------------------ PID
@pytest.mark.parametrize("x, sense", [(+0.1, +1), (-0.1, -1)])
def test_the_pid_speeds_the_belt_up_for_a_robot_ahead_and_down_for_one_behind(x, sense):
    pid = Pid(PidGains(2.0), OutputLimits(-1.0, 1.0))
    assert pid.update(0.0, x) == pytest.approx(sense * 0.2)


def test_the_pid_s_error_is_the_measurement_from_its_target_and_it_starts_at_rest():
    pid = Pid(PidGains(2.0), OutputLimits(-1.0, 1.0))
    assert pid.output == 0.0  # before any sample, and after a reset: the belt at rest
    assert pid.update(0.0, 0.3, target=0.1) == pytest.approx(0.4)
    assert pid.update(1.0, 0.3, target=0.5) == pytest.approx(-0.4)
    pid.reset()
    assert pid.output == 0.0
    assert Pid(PidGains(1.0), OutputLimits(0.5, 1.0)).output == 0.5  # rest clamped into the limits


def test_gains_and_limits_are_values_that_cannot_change_under_a_running_pid():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PidGains(1.0).proportional = 2.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        OutputLimits(0.0, 1.0).highest = 2.0


def test_the_pid_s_derivative_is_per_second_over_any_sample_interval():
    pid = Pid(PidGains(0.0, derivative=1.0), OutputLimits(-5.0, 5.0))
    pid.update(0.0, 0.0)
    assert pid.update(0.25, 0.1) == pytest.approx(0.4)  # 0.1 m in 0.25 s


def test_the_pid_has_no_kick_on_its_first_sample_and_integrates_from_there():
    pid = Pid(PidGains(1.0, integral=0.5, derivative=10.0), OutputLimits(-5.0, 5.0))
    assert pid.update(0.0, 0.2) == pytest.approx(0.2)  # no derivative, no integral yet
    assert pid.update(1.0, 0.2) == pytest.approx(0.2 + 0.5 * 0.2 * 1.0)  # the measurement held: no derivative
    assert pid.update(2.0, 0.3) == pytest.approx(0.3 + 0.5 * 0.5 + 10.0 * 0.1)  # derivative of the measurement


def test_the_pid_keeps_its_output_inside_its_limits_just_inside_and_just_outside():
    pid = Pid(PidGains(1.0), LIMITS)
    assert pid.update(0.0, 0.999) == pytest.approx(0.999)
    assert pid.update(0.1, 1.001) == 1.0
    assert pid.update(0.2, -0.001) == 0.0
    assert pid.update(0.3, 0.001) == pytest.approx(0.001)


def test_a_saturated_pid_winds_nothing_up_either_way():
    pid = Pid(PidGains(1.0, integral=1.0), LIMITS)
    pid.update(0.0, 5.0)
    for second in range(1, 20):
        assert pid.update(float(second), 5.0) == 1.0  # held at the top: the integral does not grow
    assert pid.integral == 0.0
    assert pid.update(20.0, 0.1) == pytest.approx(0.1 + 0.1)  # back inside: no wound-up overshoot
    pid.reset()
    pid.update(0.0, -5.0)
    for second in range(1, 20):
        assert pid.update(float(second), -5.0) == 0.0  # behind, the belt stopped
    assert pid.integral == 0.0


@pytest.mark.parametrize("measurement, limit", [(0.5, 1.0), (-0.5, 0.0)])
def test_a_pid_saturated_by_a_small_error_winds_nothing_up(measurement, limit):
    """An error well under a metre pushed into a limit by a strong gain, and one exactly at it."""
    pid = Pid(PidGains(4.0, integral=1.0), LIMITS)
    pid.update(0.0, measurement)
    for second in range(1, 5):
        assert pid.update(float(second), measurement) == limit
    assert pid.integral == 0.0
    at_the_top = Pid(PidGains(1.0, integral=1.0), LIMITS)
    at_the_top.update(0.0, 1.0)
    at_the_top.update(1.0, 1.0)  # the output exactly at the top is held there: no integration
    assert at_the_top.integral == 0.0 and at_the_top.output == 1.0


def test_a_saturated_pid_still_integrates_back_out_of_the_limit():
    pid = Pid(PidGains(0.0, integral=1.0), LIMITS)
    pid.update(0.0, 0.5)
    pid.update(4.0, 0.5)  # integral 2: output at the top
    assert pid.output == 1.0 and pid.integral == pytest.approx(2.0)
    pid.update(5.0, -0.5)  # the error turned: integrating down is allowed at the top
    assert pid.integral == pytest.approx(1.5)


def test_a_repeated_or_reordered_sample_changes_nothing_and_bad_input_is_refused():
    pid = Pid(PidGains(1.0, integral=1.0), LIMITS)
    pid.update(1.0, 0.2)
    before = (pid.output, pid.integral)
    assert pid.update(1.0, 0.9) == before[0] and pid.update(0.5, 0.9) == before[0]
    assert (pid.output, pid.integral) == before
    with pytest.raises(ValueError, match="finite"):
        pid.update(2.0, math.nan)
    assert (pid.output, pid.integral) == before


@pytest.mark.parametrize("gains", [dict(proportional=-1e-9), dict(proportional=1.0, integral=-1.0),
                                   dict(proportional=1.0, derivative=math.inf)])
def test_gains_must_be_finite_and_not_negative(gains):
    with pytest.raises(ValueError, match="gain"):
        PidGains(**gains)
    PidGains(0.0, 0.0, 0.0)


@pytest.mark.parametrize("lowest, highest", [(0.0, 0.0), (1.0, 0.5), (0.0, math.inf)])
def test_output_limits_must_be_an_interval(lowest, highest):
    with pytest.raises(ValueError, match="limits"):
        OutputLimits(lowest, highest)


def test_new_gains_keep_the_integral_s_share_of_the_output():
    pid = Pid(PidGains(0.0, integral=1.0), OutputLimits(-5.0, 5.0))
    pid.update(0.0, 0.5)
    pid.update(2.0, 0.5)  # integral 1.0, output 1.0
    pid.set_gains(PidGains(0.0, integral=2.0))
    assert pid.integral * 2.0 == pytest.approx(1.0)  # the same contribution: no bump
    pid.set_gains(PidGains(0.0, integral=0.5))
    assert pid.integral * 0.5 == pytest.approx(1.0)  # a lower gain: the same contribution too
    pid.set_gains(PidGains(0.0, integral=0.0))
    assert pid.integral == 0.0


def test_an_output_exactly_at_its_lower_limit_winds_nothing_down():
    pid = Pid(PidGains(1.0, integral=1.0), LIMITS)
    pid.update(0.0, 0.1)
    pid.update(1.0, 0.1)  # integral 0.1
    pid.update(2.0, -0.1)  # 1 * -0.1 + 1 * 0.1 = 0: at the lower limit, pushed further down
    assert pid.integral == pytest.approx(0.1) and pid.output == 0.0


def test_an_integral_turned_on_starts_from_zero():
    """While its gain is zero the integral does not run: turning it on later gives no bump."""
    pid = Pid(PidGains(1.0), OutputLimits(-5.0, 5.0))
    pid.update(0.0, 0.5)
    pid.update(10.0, 0.5)
    assert pid.integral == 0.0
    pid.set_gains(PidGains(1.0, integral=1.0))
    assert pid.update(11.0, 0.5) == pytest.approx(0.5 + 0.5 * 1.0)


# ------------------------------------------------------------------ belt
CALIBRATION = DutyCalibration.from_lists([0.05, 0.5, 1.0, 2.0], [0.02, 0.2, 0.45, 1.0])


@pytest.mark.parametrize("speed, duty", [(0.0, 0.0), (-0.3, 0.0), (0.0499, 0.0), (0.05, 0.02), (0.275, 0.11),
                                         (1.0, 0.45), (1.5, 0.725), (2.0, 1.0), (2.5, 1.0)])
def test_the_calibration_table_maps_speed_to_duty_at_and_between_its_points(speed, duty):
    assert CALIBRATION.duty(speed) == pytest.approx(duty)


@pytest.mark.parametrize("duty, speed", [(0.0, 0.0), (0.0199, 0.0), (0.02, 0.05), (0.725, 1.5), (1.0, 2.0)])
def test_the_calibration_reads_backwards_for_the_belt_s_speed(duty, speed):
    assert CALIBRATION.speed(duty) == pytest.approx(speed)


@pytest.mark.parametrize("speeds, duties, words", [
    ([0.1], [0.1], "two or more"), ([0.1, 0.2], [0.1], "two or more"), ([0.1, 0.2], [0.1, 0.2, 0.3], "two or more"),
    ([0.1, 0.1], [0.1, 0.2], "speeds must increase"), ([0.1, 0.2], [0.3, 0.2], "duties must increase"),
    ([-0.01, 0.2], [0.1, 0.2], "start at 0"), ([0.0, 0.2], [MIN_DRIVER_DUTY - 1e-6, 0.2], "driver's range"),
    ([0.0, 0.2], [0.1, 1.0 + 1e-6], "driver's range"), ([0.0, math.nan], [0.1, 0.2], "finite")])
def test_a_calibration_that_cannot_be_read_is_refused(speeds, duties, words):
    with pytest.raises(ValueError, match=words):
        DutyCalibration.from_lists(speeds, duties)
    DutyCalibration.from_lists([0.0, 0.2], [MIN_DRIVER_DUTY, 1.0])


def test_the_ramp_starts_where_the_belt_is_and_keeps_within_its_acceleration_both_ways():
    ramp = SpeedRamp(2.0)
    assert ramp.step(10.0, 1.0) == 0.0  # the first step: no time has passed, no jump
    assert ramp.step(10.1, 1.0) == pytest.approx(0.2)
    assert ramp.step(10.2, 0.25) == pytest.approx(0.25)  # within reach: exactly there
    assert ramp.step(10.2, 5.0) == pytest.approx(0.25)  # no time: no change
    assert ramp.step(10.3, -1.0) == pytest.approx(0.05)
    assert ramp.step(10.4, 0.0) == 0.0 and ramp.stopped()
    with pytest.raises(ValueError, match="positive"):
        ramp.set_acceleration(0.0)
    assert MAX_BELT_SPEED == 2.0


def test_the_motor_turns_with_the_pulleys_and_the_belt_was_sized_for_2_m_s2():
    assert motor_rpm(2.0, pulley_ratio=2.0) == pytest.approx(2.0 * 763.94, abs=0.01)
    assert motor_rpm(2.0, drum_radius=0.05) == pytest.approx(763.94 / 2.0, abs=0.005)
    assert (MAX_BELT_SPEED, MAX_BELT_ACCELERATION) == (2.0, 2.0)  # thesis 11.1.3


def test_a_calibration_is_read_at_its_fastest_speed_and_is_a_value():
    assert CALIBRATION.max_speed == 2.0
    with pytest.raises(ValueError, match="two or more"):
        DutyCalibration.from_lists([0.1, 0.2, 0.3], [0.1, 0.2])  # more speeds than duties
    with pytest.raises(ValueError, match=r"got -0\.01"):
        DutyCalibration.from_lists([-0.01, 0.2], [0.1, 0.2])
    with pytest.raises(ValueError, match=r"got 0\.0005 \.\. 0\.2"):
        DutyCalibration.from_lists([0.0, 0.1, 0.2], [0.0005, 0.1, 0.2])
    with pytest.raises(ValueError, match=r"got 0\.1 \.\. 1\.5"):
        DutyCalibration.from_lists([0.0, 0.1, 0.2], [0.1, 0.2, 1.5])
    with pytest.raises(dataclasses.FrozenInstanceError):
        CALIBRATION.speeds = (0.0, 1.0)
    three = DutyCalibration.from_lists([0.0, 1.0, 2.0], [0.1, 0.3, 1.0])
    assert three.duty(1.5) == pytest.approx(0.65) and three.duty(0.5) == pytest.approx(0.2)
    assert three.duty(0.0) == 0.0  # a table from 0 m/s: zero is still a stop, not its first duty
    assert DutyCalibration.from_lists([0.0, 1.5], [0.1, 0.8]).max_speed == 1.5  # need not end at full duty


def test_the_drive_refuses_a_bad_set_point_clamps_a_fast_one_and_takes_the_rest():
    drive = BeltDrive(CALIBRATION, acceleration=2.0, set_point_timeout_s=0.5)
    assert "finite" in drive.set_point(math.nan, 0.0) and drive.target == 0.0
    assert "one way" in drive.set_point(-0.001, 0.0) and drive.target == 0.0
    assert drive.watchdog.last_fed is None  # a refused set-point does not keep the belt going
    assert drive.set_point(0.0, 0.0) == "" and drive.target == 0.0  # a stop is a set-point
    assert drive.set_point(2.0, 0.0) == "" and drive.target == 2.0  # exactly the fastest: taken
    assert "clamped" in drive.set_point(2.001, 0.0) and drive.target == 2.0


def test_the_drive_ramps_to_its_set_point_integrates_its_travel_and_stops_on_silence():
    drive = BeltDrive(CALIBRATION, acceleration=2.0, set_point_timeout_s=0.5)
    first = drive.step(0.0)
    assert first.silent and first.speed == 0.0 and first.duty == 0.0 and first.travel == 0.0  # none heard yet
    drive.set_point(1.0, 0.0)
    step = drive.step(0.25)
    assert not step.silent and step.speed == pytest.approx(0.5) and step.duty == pytest.approx(CALIBRATION.duty(0.5))
    assert step.travel == pytest.approx(0.5 * 0.5 * 0.25)  # the trapezoid of 0 .. 0.5 m/s over 0.25 s
    again = drive.step(0.25)  # the same instant: no travel
    assert again.travel == pytest.approx(step.travel)
    at_the_timeout = drive.step(0.5)  # exactly the timeout after the set-point: still fresh
    assert not at_the_timeout.silent and at_the_timeout.speed == pytest.approx(1.0)
    drive.set_point(1.0, 0.625)
    assert not drive.step(1.125).silent and drive.step(1.125).speed == pytest.approx(1.0)
    late = drive.step(1.125 + 0.0078125)  # just past it: silent, ramping down
    assert late.silent and late.speed == pytest.approx(1.0 - 2.0 * 0.0078125)
    assert drive.step(2.0).speed == 0.0


def test_the_drive_s_travel_is_the_trapezoid_between_steps_and_time_going_back_adds_nothing():
    drive = BeltDrive(CALIBRATION, acceleration=2.0, set_point_timeout_s=10.0)
    drive.set_point(1.0, 100.0)
    drive.step(100.0)
    drive.step(100.25)  # 0 -> 0.5 m/s
    before = drive.step(100.5)  # 0.5 -> 1.0 m/s
    assert before.travel == pytest.approx(0.5 * 0.5 * 0.25 + 0.75 * 0.25)
    assert drive.step(100.4).travel == pytest.approx(before.travel)  # a clock that went back
    with pytest.raises(dataclasses.FrozenInstanceError):
        before.duty = 0.0


# ------------------------------------------------------------------ frames and zones
def test_the_robot_s_place_is_read_in_the_bench_s_frame():
    bench = TrackedPose((1.0, 2.0, 0.3), yaw_quaternion(math.pi / 2.0), 0.0)  # the belt runs along world y
    robot = TrackedPose((1.0, 2.5, 0.4), yaw_quaternion(math.pi / 2.0), 0.0)
    assert position_on_bench(robot, bench) == pytest.approx((0.5, 0.0, 0.1))  # ahead of the centre
    robot = TrackedPose((0.8, 2.0, 0.4), yaw_quaternion(0.0), 0.0)
    assert position_on_bench(robot, bench) == pytest.approx((0.0, 0.2, 0.1))  # to the bench's left
    assert rotate_into((0.0, 0.0, 0.0, 1.0), (1.0, 2.0, 3.0)) == pytest.approx((1.0, 2.0, 3.0))
    tilted = (math.sin(math.pi / 4.0), 0.0, 0.0, math.cos(math.pi / 4.0))  # roll 90 deg
    assert rotate_into(tilted, (0.0, 0.0, 1.0)) == pytest.approx((0.0, 1.0, 0.0))


def test_a_pose_must_be_finite_with_a_unit_quaternion():
    with pytest.raises(ValueError, match="unit quaternion"):
        TrackedPose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.01), 0.0)
    with pytest.raises(ValueError, match="finite"):
        TrackedPose((math.nan, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0)
    TrackedPose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0009), 0.0)


@pytest.mark.parametrize("x, y, words", [(0.6, 0.0, ""), (0.6001, 0.0, "front edge"), (-0.6001, 0.0, "rear edge"),
                                         (0.0, 0.3, ""), (0.0, 0.3001, "left edge"), (0.0, -0.3001, "right edge")])
def test_a_zone_is_inside_up_to_its_edges(x, y, words):
    zone = Zone(0.6, 0.3)
    assert zone.contains(x, y) == (words == "")
    assert (words in zone.why_outside(x, y, "robot")) and (zone.why_outside(x, y, "robot") == "") == (words == "")


# ------------------------------------------------------------------ the bench's control
SETTINGS = BenchSettings(gains=PidGains(1.0, integral=0.2), limits=OutputLimits(0.0, MAX_BELT_SPEED),
                         acceleration=2.0, pose_timeout_s=0.25, safe_zone=Zone(0.6, 0.3),
                         capture_volume=Zone(3.0, 2.0))
BENCH = TrackedPose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0)


def robot_at(x: float, y: float = 0.0) -> TrackedPose:
    return TrackedPose((x, y, 0.1), (0.0, 0.0, 0.0, 1.0), 0.0)


def control_with(x: float, now: float = 0.0) -> BenchControl:
    control = BenchControl(SETTINGS)
    control.pose("bench", BENCH, now)
    control.pose("robot", robot_at(x), now)
    return control


def test_the_belt_stays_stopped_until_both_trackables_are_heard():
    control = BenchControl(SETTINGS)
    assert control.step(0.0).state is BenchState.WAITING
    control.pose("robot", robot_at(0.3), 0.0)
    order = control.step(0.1)
    assert (order.state, order.speed) == (BenchState.WAITING, 0.0)
    control.pose("bench", BENCH, 0.1)
    order = control.step(0.2)
    assert order.state is BenchState.RUNNING and order.error == pytest.approx(0.3)
    assert order.speed == pytest.approx(0.2)  # 2 m/s^2 for 0.1 s from the stopped belt: no jump to 0.3
    control.pose("robot", robot_at(0.3), 0.3)
    control.pose("bench", BENCH, 0.3)
    assert control.step(0.3).speed == pytest.approx(0.3 + 0.2 * 0.3 * 0.1)  # the PID's, reachable now


def test_a_silent_trackable_stops_the_belt_just_past_its_timeout_and_the_fault_holds():
    control = control_with(0.3)
    for step in range(1, 6):
        control.step(0.05 * step)
    running = control.step(0.25)
    assert running.state is BenchState.RUNNING and running.speed > 0.0  # at exactly the timeout: still fresh
    control.pose("robot", robot_at(0.3), 0.25)
    stopping = control.step(0.2501)  # the bench's pose, last at 0.0, is now 0.2501 s old
    assert stopping.state is BenchState.FAULT and "bench trackable's pose is silent" in stopping.reason
    assert stopping.speed < running.speed  # ramping down
    assert control.reset(0.26).startswith("the fault cannot be cleared: the bench")
    control.pose("bench", BENCH, 0.27)
    assert control.step(0.28).state is BenchState.FAULT  # held until reset
    assert control.reset(0.29) == ""
    assert control.step(0.3).state is BenchState.RUNNING


@pytest.mark.parametrize("x, y, inside", [(0.6, 0.0, True), (0.6001, 0.0, False), (-0.6001, 0.0, False),
                                          (0.0, 0.3001, False), (0.0, -0.3, True)])
def test_leaving_the_safe_zone_ramps_the_belt_to_a_stop(x, y, inside):
    control = BenchControl(SETTINGS)
    control.pose("bench", BENCH, 0.0)
    control.pose("robot", robot_at(x, y), 0.0)
    order = control.step(0.0)
    assert (order.state is BenchState.RUNNING) == inside
    if not inside:
        assert "the robot left the safe zone" in order.reason and order.speed == 0.0


def test_leaving_the_capture_volume_is_a_fault_even_on_the_bench():
    control = BenchControl(SETTINGS)
    far_bench = TrackedPose((3.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0)
    control.pose("bench", far_bench, 0.0)
    control.pose("robot", robot_at(3.0001), 0.0)  # at the bench's centre, beyond the cameras' box
    order = control.step(0.0)
    assert order.state is BenchState.FAULT and "capture volume" in order.reason
    control.pose("robot", robot_at(3.0), 0.1)
    assert control.reset(0.1) == ""


def test_the_capture_volume_holds_across_the_bench_too():
    control = BenchControl(SETTINGS)
    control.pose("bench", BENCH, 0.0)
    control.pose("robot", TrackedPose((0.0, 2.0001, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0), 0.0)  # z inside, y not
    assert "capture volume" in control.step(0.0).reason


def test_a_held_fault_keeps_its_first_reason_and_its_belt_stays_stopped():
    control = control_with(0.3)
    control.step(0.0)
    control.step(0.1)
    silent = control.step(0.3)  # both trackables last heard at 0.0: silent
    assert silent.state is BenchState.FAULT and "silent" in silent.reason
    control.pose("bench", BENCH, 0.35)
    control.pose("robot", robot_at(0.9), 0.35)  # now also out of the safe zone
    held = control.step(0.35)
    assert held.reason == silent.reason
    assert control.step(5.0).speed == 0.0 and control.step(6.0).speed == 0.0  # stopped, never backwards


def test_the_error_is_from_the_target_and_new_settings_take_effect_at_once():
    control = BenchControl(replace(SETTINGS, target_x=0.1))
    control.pose("bench", BENCH, 0.0)
    control.pose("robot", robot_at(0.3), 0.0)
    assert control.step(0.0).error == pytest.approx(0.2)
    control.apply(replace(SETTINGS, pose_timeout_s=1.0))
    assert control.step(0.9).state is BenchState.RUNNING  # the old 0.25 s would have stopped it
    assert not control.silent(1.0) and control.silent(1.0001)
    with pytest.raises(dataclasses.FrozenInstanceError):
        SETTINGS.target_x = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        control.step(1.0).speed = 1.0


def test_the_belt_settles_at_the_robot_s_walking_speed():
    """A robot walking at 0.15 m/s on a belt that carries it back: the PID's integral makes the
    belt's speed the robot's, with the robot back at the centre."""
    control, x, walking, period = BenchControl(SETTINGS), 0.0, 0.15, 0.01
    control.pose("bench", BENCH, 0.0)
    order = None
    for step in range(6000):
        now = step * period
        control.pose("robot", robot_at(x), now)
        control.pose("bench", BENCH, now)
        order = control.step(now)
        x += (walking - order.speed) * period
    assert order.state is BenchState.RUNNING
    assert order.speed == pytest.approx(walking, abs=1e-3) and x == pytest.approx(0.0, abs=5e-3)


# ------------------------------------------------------------------ frames, zones and pairing: edges
def quaternion_matrix(x: float, y: float, z: float, w: float) -> list[list[float]]:
    """The rotation matrix of a unit quaternion (the textbook formula, independent of rotate_into)."""
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


@pytest.mark.parametrize("seed", range(5))
def test_a_vector_is_taken_into_any_tilted_frame_as_its_rotation_matrix_transposed_does(seed):
    random = np.random.default_rng(seed)
    q = random.normal(size=4)
    x, y, z, w = q / np.linalg.norm(q)
    vector = tuple(random.uniform(-2.0, 2.0, 3))
    expected = np.asarray(quaternion_matrix(x, y, z, w)).T @ np.asarray(vector)
    assert rotate_into((x, y, z, w), vector) == pytest.approx(tuple(expected), abs=1e-12)


@pytest.mark.parametrize("orientation, accepted", [((0.0, 0.0, 0.0, 1.0009), True), ((0.0, 0.0, 0.0, 1.0011), False),
                                                   ((0.0, 0.0, 0.0, 0.9989), False), ((0.0, 0.0, 0.0, 0.0005), False),
                                                   ((0.0, 0.0, 0.0, 2.0), False)])
def test_a_tracked_orientation_is_a_unit_quaternion_to_a_thousandth(orientation, accepted):
    if accepted:
        TrackedPose((0.0, 0.0, 0.0), orientation, 0.0)
    else:
        with pytest.raises(ValueError, match="unit quaternion"):
            TrackedPose((0.0, 0.0, 0.0), orientation, 0.0)


@pytest.mark.parametrize("half_length, half_width", [(0.0, 1.0), (1.0, 0.0), (-1.0, 1.0), (1.0, -1.0)])
def test_a_zone_has_positive_extents(half_length, half_width):
    with pytest.raises(ValueError, match="positive"):
        Zone(half_length, half_width)


@pytest.mark.parametrize("x, y, words", [(0.7, 0.0, "0.100 m beyond its front edge (x +0.700 m)"),
                                         (-0.75, 0.0, "0.150 m beyond its rear edge (x -0.750 m)"),
                                         (0.0, 0.35, "0.050 m beyond its left edge (y +0.350 m)"),
                                         (0.0, -0.4, "0.100 m beyond its right edge (y -0.400 m)")])
def test_leaving_a_zone_says_which_edge_and_by_how_much(x, y, words):
    assert Zone(0.6, 0.3).why_outside(x, y, "the robot left the safe zone") == f"the robot left the safe zone: {words}"


def test_pairing_takes_a_tolerance_of_zero_or_more_and_keeps_its_newest_waiting_robot_poses():
    with pytest.raises(ValueError, match="0 or more"):
        CapturePairing(-1e-9)
    pairing = CapturePairing(0.0)
    assert pairing.max_waiting == 240
    for index in range(241):  # the bench silent: robot poses wait, the oldest dropped past 240
        pairing.robot(TrackedPose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 1.0 + index / 120.0))
    pairs = pairing.bench(TrackedPose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 1.0 + 240 / 120.0))
    assert len(pairs) == 240 and pairs[0][0].stamp == pytest.approx(1.0 + 1 / 120.0)
    assert [robot.stamp for robot, _ in pairs] == sorted(robot.stamp for robot, _ in pairs)  # oldest first
