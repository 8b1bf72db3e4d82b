"""Lockstep (docs/simulation.md "Lockstep"): the same orders give the same run, bit for bit, at any
speed and on any load; a participant that dies does not freeze the simulation silently.

Each run is the sim profile on real DDS, recorded: stand up, walk two tripod cycles, stop. One run
goes as fast as it computes beside a process that keeps a core busy, the loop's nodes sharing one
process (the profile as shipped); the other at 2x real time with every node in a process of its
own. Their recorded leg states and ground truth (payloads and sim stamps) and the harness' figures
must be identical: neither the speed, nor the load, nor where the nodes run changes the run.
"""

from __future__ import annotations

import math
import os
import signal
import time
from pathlib import Path

import pytest
import rclpy

from clhero_core.recording.reader import read_recording
from clhero_core.ros.messages import header_stamp_ns
from clhero_core.ros.topics import LEGS_STATE
from clhero_harness.cpu_load import a_busy_core
from clhero_harness.lockstep_driver import LockstepFault
from clhero_harness.sim_session import SimulatedRobot
from clhero_sim_control.sim_control_interface import GROUND_TRUTH_TOPIC

pytestmark = pytest.mark.slow

WALK_CYCLES = 2



def walk_once(tmp_path: Path, name: str, real_time_factor: float, separate_processes: bool = False) -> dict:
    """Stand up, walk, stop: the harness' figures and the recording's streams."""
    recording = tmp_path / f"{name}.mcap"
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        with SimulatedRobot(real_time_factor=real_time_factor, context=context, log_dir=tmp_path / name,
                            recording=recording, separate_processes=separate_processes) as robot:
            stood_at = robot.stand_up()
            walk = robot.walk(WALK_CYCLES)
            robot.wait_sim_time(0.2)
            figures = {"stand_up": stood_at, "walk": (walk.begin_time, walk.start, walk.end, walk.distance_m),
                       "end": robot.sim_time(), "legs": list(robot.observer.legs)}
    finally:
        rclpy.shutdown(context=context)
    recorded = read_recording(recording)
    streams = {}
    for topic in (f"/{LEGS_STATE}", f"/{GROUND_TRUTH_TOPIC}"):
        messages, seen = [], set()
        for message in recorded.on(topic):
            stamp = header_stamp_ns(message.data) or 0  # None: the first outputs, stamped 0
            if stamp in seen:  # the first tick, published again until the stack answered it
                continue
            seen.add(stamp)
            messages.append((stamp, message.data))
        streams[topic] = messages
    figures["streams"] = streams
    return figures


def common_span(first: list, second: list) -> tuple[list, list]:
    """Both streams from the first stamp both hold (a recorder may hear a stream a tick later)."""
    start = max(first[0][0], second[0][0])
    end = min(first[-1][0], second[-1][0])
    return ([item for item in first if start <= item[0] <= end], [item for item in second if start <= item[0] <= end])


def once_each(samples: list) -> list:
    """The samples with a repeat of the one before (the same stamp) dropped, after checking that it
    is the same state: a repeated tick publishes its state again as it was."""
    kept = []
    for sample in samples:
        if kept and sample.time == kept[-1].time:
            assert sample == kept[-1], f"two different leg states stamped {sample.time}"
            continue
        kept.append(sample)
    return kept


def test_the_same_orders_give_the_same_run_fast_and_loaded_or_slow(tmp_path):
    with a_busy_core():
        loaded = walk_once(tmp_path, "loaded", 0.0)
    slow = walk_once(tmp_path, "slow", 2.0, separate_processes=True)
    assert loaded["stand_up"] == slow["stand_up"]
    assert loaded["walk"] == slow["walk"]
    assert loaded["walk"][3] > 0.2  # it walked
    assert loaded["end"] == slow["end"]
    # every leg state the harness saw, to the bit, over the span both saw (the first may differ by a
    # repeat); a tick published again is the same state twice, counted once
    first, second = once_each(loaded["legs"]), once_each(slow["legs"])
    start, end = max(first[0].time, second[0].time), min(first[-1].time, second[-1].time)
    first = [sample for sample in first if start <= sample.time <= end]
    second = [sample for sample in second if start <= sample.time <= end]
    assert len(first) > 400 and first == second
    for topic in loaded["streams"]:
        first, second = common_span(loaded["streams"][topic], slow["streams"][topic])
        assert len(first) > 200, topic
        assert first == second, f"{topic}: the recorded streams differ"


def test_a_pattern_process_that_hangs_is_named_the_legs_halted_and_the_simulation_goes_on(tmp_path):
    """SIGSTOP the patterns mid-walk: the barrier names them after lockstep_timeout_s (2 s here) and
    halts the legs; the harness is told; the simulation's clock goes on. Every entry in a process of
    its own, so that the one stopped holds the patterns alone."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        with SimulatedRobot(real_time_factor=0.0, context=context, log_dir=tmp_path / "hang",
                            overrides=["command_interface.lockstep_timeout_s=2.0"], separate_processes=True) as robot:
            robot.stand_up()
            robot.start_pattern("alternating_tripod")
            robot.wait_sim_time(0.5)
            patterns = robot.bringup.processes["gait_patterns"]
            os.kill(patterns.pid, signal.SIGSTOP)
            try:
                with pytest.raises(LockstepFault, match="gait_patterns|stand_up") as fault:
                    robot.wait_sim_time(5.0, timeout=20.0)
                assert "halted" in str(fault.value)
                robot.let_go()
                before = robot.observer.status.sim_time
                time.sleep(1.0)
                assert robot.observer.status.sim_time > before + 0.1  # not frozen
                legs = robot.latest_legs()
                assert max(abs(velocity) for velocity in legs.velocities) < 0.5  # halted
            finally:
                os.kill(patterns.pid, signal.SIGCONT)
    finally:
        rclpy.shutdown(context=context)


def status_after(robot: SimulatedRobot, wall_s: float):
    """The simulation's status as it stands wall_s from now (its own timer publishes it)."""
    time.sleep(wall_s)
    return robot.observer.status


def test_a_script_holds_a_tick_past_the_simulations_timeout(tmp_path):
    """The simulation's own lockstep_timeout_s (1 s here) guards against a command interface that
    hangs, not against a script that decides: held 3 s, the tick waits without a fault, because the
    command interface announces it again while it waits; then the script goes on in step."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        with SimulatedRobot(real_time_factor=0.0, context=context, log_dir=tmp_path / "held",
                            overrides=["sim_control_interface.lockstep_timeout_s=1.0"],
                            separate_processes=True) as robot:
            robot.wait_sim_time(0.1)
            held = robot.sim_time()
            status = status_after(robot, 3.0)
            assert status.lockstep_fault == "", status.lockstep_fault
            assert status.sim_time == pytest.approx(held, abs=1e-9)  # waiting at the tick held
            robot.wait_sim_time(0.1)  # in step as before
            assert robot.sim_time() == pytest.approx(held + 0.1, abs=0.0101)
    finally:
        rclpy.shutdown(context=context)
