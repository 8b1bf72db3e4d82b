"""Every sense in both directions and every limit just inside and just outside its edge, on the
ROS-free cores: silence timeouts, pad triggers and dead zones, the cmd_vel mapping's thresholds and
senses, terrain parameter ranges, the drives' heartbeat watch and the drive law's speed limit."""

from __future__ import annotations

import contextlib
import math
from dataclasses import fields, replace

import pytest

from clhero_core.drive_law import Drive, DriveParameters
from clhero_core.silence_watchdog import SilenceWatchdog
from clhero_hw_control.emulated_comms import HeartbeatConsumer
from clhero_hw_control.epos_objects import CONSUMER_HEARTBEAT_TIME
from clhero_sim_control.terrain import WORLD_KINDS, parse_world
from clhero_teleop.pad_mapping import PadMapping, PadReading, PadTeleop, StickSettings, Trigger
from clhero_teleop.velocity_mapping import IDLE_PATTERN, TURN_PATTERN, WALK_PATTERN, MappingSettings, plan

#: How far past an edge "just outside" is (and how far before it "just inside").
NUDGE = 1e-6


@pytest.mark.parametrize("timeout", [0.05, 0.25, 1.0])
def test_a_silence_watchdog_holds_at_its_timeout_and_trips_just_past_it(timeout):
    watchdog = SilenceWatchdog(timeout)
    watchdog.feed(0.0)
    assert not watchdog.expired(timeout - NUDGE)
    assert not watchdog.expired(timeout)  # silence of exactly the timeout is still fresh
    assert watchdog.expired(timeout + NUDGE) and watchdog.trips == 1
    with pytest.raises(ValueError):
        SilenceWatchdog(0.0)
    assert SilenceWatchdog(NUDGE).timeout == NUDGE


def test_an_axis_trigger_fires_at_its_threshold_in_its_own_sense_only():
    for sense in (1.0, -1.0):
        trigger = Trigger.from_mapping({"axis": 2, "sense": sense, "threshold": 0.5})

        def reading(value: float) -> PadReading:
            return PadReading(axes=[0.0, 0.0, value], buttons=[], time=0.0)

        assert trigger.held(reading(sense * 0.5)) and trigger.held(reading(sense * 1.0))
        assert not trigger.held(reading(sense * (0.5 - NUDGE)))
        assert not trigger.held(reading(-sense * 1.0))  # the other sense never fires it
    for threshold in (0.0, 1.0 + NUDGE, -0.5):
        with pytest.raises(ValueError):
            Trigger.from_mapping({"axis": 0, "threshold": threshold})
    assert Trigger.from_mapping({"axis": 0, "threshold": 1.0}).threshold == 1.0


def test_the_stick_dead_zone_edge_gives_zero_and_each_stick_keeps_its_sense():
    sticks = StickSettings()
    teleop = PadTeleop(PadMapping((), None, sticks))

    def velocity(linear: float, angular: float) -> tuple[float, float]:
        axes = [0.0] * 4
        axes[sticks.linear_axis], axes[sticks.angular_axis] = linear, angular
        return teleop.stick_velocity(PadReading(axes=axes, buttons=[], time=0.0), 0.0)

    edge = sticks.dead_zone
    assert velocity(edge, edge) == (0.0, 0.0) and velocity(-edge, -edge) == (0.0, 0.0)
    for sense in (1.0, -1.0):
        linear, angular = velocity(sense * (edge + 1e-3), sense * (edge + 1e-3))
        assert 0.0 < sense * linear < 0.01 * sticks.max_linear and 0.0 < sense * angular < 0.01 * sticks.max_angular
        assert velocity(sense, 0.0) == (pytest.approx(sense * sticks.max_linear), 0.0)
        assert velocity(0.0, sense) == (0.0, pytest.approx(sense * sticks.max_angular))
    silent = PadReading(axes=[1.0] * 4, buttons=[], time=0.0)
    assert teleop.stick_velocity(silent, teleop.timeout_s) != (0.0, 0.0)  # at its timeout: still fresh
    assert teleop.stick_velocity(silent, teleop.timeout_s + NUDGE) == (0.0, 0.0)  # just past: silent


def test_the_cmd_vel_thresholds_are_inclusive_and_every_sense_picks_its_gait():
    settings = MappingSettings()
    low, turn_low = settings.min_linear_speed, settings.min_angular_speed
    assert plan(settings, low - NUDGE, 0.0).pattern == IDLE_PATTERN
    assert plan(settings, 0.0, turn_low - NUDGE).pattern == IDLE_PATTERN
    for sense, direction in ((1.0, "forward"), (-1.0, "backward")):
        walking = plan(settings, sense * low, 0.0)
        assert walking.pattern == WALK_PATTERN and walking.args["direction"] == direction
        assert math.copysign(1.0, walking.expected_speed) == sense
    for sense, direction in ((1.0, "left"), (-1.0, "right")):
        turning = plan(settings, 0.0, sense * turn_low)
        assert turning.pattern == TURN_PATTERN and turning.args["direction"] == direction
        assert math.copysign(1.0, turning.expected_yaw_rate) == sense
        arc = plan(settings, 0.1, sense * 0.1)  # an arc turns the way the yaw rate says, forward or back
        assert math.copysign(1.0, arc.args["steering"]) == sense and math.copysign(1.0, arc.expected_yaw_rate) == sense
        back_arc = plan(settings, -0.1, sense * 0.1)
        assert math.copysign(1.0, back_arc.expected_yaw_rate) == sense


@pytest.mark.parametrize("kind", sorted(kind for kind, world in WORLD_KINDS.items() if world.RANGES))
def test_every_terrain_parameter_is_accepted_at_its_edges_and_refused_just_past_them(kind):
    world_type = WORLD_KINDS[kind]
    integers = {field.name for field in fields(world_type) if isinstance(getattr(world_type(), field.name), int)}
    for name, (low, high) in world_type.RANGES.items():
        step = 1 if name in integers else max(NUDGE, 1e-6 * abs(high))
        for inside in (low, high):
            world = replace(world_type(), **{name: inside})
            if kind == "uneven" and name == "length_m":
                world = replace(world, ramp_m=min(world.ramp_m, inside / 2))
            world.check()
        for outside in (low - step, high + step):
            with pytest.raises(ValueError, match=name):
                replace(world_type(), **{name: outside}).check()
    assert parse_world(kind) == world_type()


class _Drive:
    """What a HeartbeatConsumer reads of its drive: the 0x1016 entry and the clock."""

    def __init__(self, producer: int, milliseconds: int) -> None:
        self.silent = False
        self.now = 0.0
        self.entry = (producer << 16) | milliseconds
        self.lock = contextlib.nullcontext()

    def value(self, index: int, subindex: int) -> int:
        assert index == CONSUMER_HEARTBEAT_TIME
        return self.entry if subindex == 1 else 0

    def clock(self) -> float:
        return self.now


def test_the_drives_heartbeat_watch_holds_at_its_time_and_trips_just_past_it_once():
    drive = _Drive(producer=100, milliseconds=250)
    consumer = HeartbeatConsumer(drive)
    assert consumer.producer() == (100, pytest.approx(0.25))
    assert not consumer.timed_out(100.0)  # nothing heard yet: nothing to miss
    drive.now = 1.0
    consumer._on_heartbeat(0x700 + 100, b"\x05", 0.0)  # noqa: SLF001 - the frame callback
    assert not consumer.timed_out(1.0 + 0.25 - NUDGE) and not consumer.timed_out(1.25)
    assert consumer.timed_out(1.25 + NUDGE)
    assert not consumer.timed_out(2.0)  # once per silence
    drive.entry = 0
    assert consumer.producer() == (0, 0.0) and not consumer.timed_out(10.0)


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_the_drive_law_takes_its_top_speed_in_either_sense_and_nothing_beyond(sense):
    parameters = DriveParameters()
    for asked, taken in ((0.5 * parameters.max_velocity, 0.5 * parameters.max_velocity),
                         (parameters.max_velocity, parameters.max_velocity),
                         (parameters.max_velocity + NUDGE, parameters.max_velocity),
                         (2.0 * parameters.max_velocity, parameters.max_velocity)):
        drive = Drive(parameters)
        drive.enable(True)
        drive.command(0.0, sense * asked, 0.0, 0.0, True, False)
        assert drive.commanded_velocity == pytest.approx(sense * taken)
    with pytest.raises(ValueError):
        DriveParameters(max_velocity=-NUDGE)
    assert DriveParameters(max_velocity=0.0).max_velocity == 0.0
    with pytest.raises(ValueError):
        DriveParameters(continuous_torque=parameters.peak_torque + NUDGE)
    assert DriveParameters(continuous_torque=parameters.peak_torque).continuous_torque == parameters.peak_torque
