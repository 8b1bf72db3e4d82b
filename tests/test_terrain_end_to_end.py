"""The gaits on terrain through the whole chain, and the gait study on a small grid, both in
separate processes on MuJoCo."""

from __future__ import annotations

import csv
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest
from robot_checks import simulated_stack

from clhero_core.leg_geometry import cycloid_half_step
from clhero_sim_control.terrain import SlopeWorld, StepWorld, world_spec

pytestmark = pytest.mark.slow

REAL_TIME_FACTOR = 2.0
STANDING_HIP_HEIGHT_M = 0.15  # about: the hips over the ground a stance leg stands on
SIM_TIMEOUT_S = 90.0


def crossing(tmp_path, world, pattern: str):
    with simulated_stack(tmp_path, REAL_TIME_FACTOR, stand=True,
                         overrides=[f"sim_control_interface.world={world_spec(world)}"]) as robot:
        result = robot.cross(pattern, world.goal_x_m, sim_timeout_s=SIM_TIMEOUT_S)
        robot.wait_sim_time(0.5)
        return result, robot.latest_pose()


def test_the_tripod_walks_up_a_15_deg_slope_onto_its_top(tmp_path):
    world = SlopeWorld(angle_deg=15.0)
    result, settled = crossing(tmp_path, world, "alternating_tripod")
    assert result.reached and not result.fell, result
    assert settled.z == pytest.approx(world.top_height_m + STANDING_HIP_HEIGHT_M, abs=0.03)
    assert abs(math.degrees(settled.pitch)) < 10.0  # level again on the top
    assert result.average_speed_m_per_s > 0.05


def test_step_climb_climbs_a_10_cm_step_and_walks_on(tmp_path):
    world = StepWorld(height_m=0.10)
    result, settled = crossing(tmp_path, world, "step_climb")
    assert result.reached and not result.fell, result
    assert result.end.x >= world.start_m + 0.5  # the whole chassis on the step, and beyond
    assert settled.z == pytest.approx(world.height_m + STANDING_HIP_HEIGHT_M, abs=0.03)
    # on the top, upright; halted mid-wave the body keeps the wave's pitch (up to about 20 deg on
    # level ground, docs/design-notes.md §11)
    assert abs(math.degrees(settled.pitch)) < 25.0 and abs(math.degrees(settled.roll)) < 10.0


#: Four points well inside the walking region (at 45 deg, 2 rad/s the swing is at the edge of keeping up).
def test_step_climb_keeps_its_phases_going_against_a_wall(tmp_path):
    """A 30 cm wall (above the hips) holds the swinging front legs: each phase ends after
    phase_timeout_factor (2) times its nominal 0.4 s, so the gait never stalls on a held leg."""
    world = StepWorld(height_m=0.3)
    with simulated_stack(tmp_path, REAL_TIME_FACTOR, stand=True,
                         overrides=[f"sim_control_interface.world={world_spec(world)}"]) as robot:
        begin = robot.start_pattern("step_climb")
        assert robot.wait_sim_time(20.0)
        phases = [entry.time - begin for entry in robot.entries("step_climb", since=begin) if entry.state >= 3]
        robot.orders.stop("step_climb")
        assert robot.latest_pose().x < world.start_m  # it did not climb the wall
    assert len(phases) >= 15, phases  # at most 0.8 s each, and some shorter
    assert phases[-1] > 17.0, phases  # still cycling at the end
    assert all(later - earlier <= 0.8 + 0.3 for earlier, later in zip(phases[4:], phases[5:])), phases


STUDY = [sys.executable, "-m", "clhero_harness.gait_study_runner", "--angles", "45,60", "--velocities", "0.5,1",
         "--cycles", "2"]


def study(output) -> subprocess.CompletedProcess:
    return subprocess.run([*STUDY, "--output", str(output)], capture_output=True, text=True, timeout=600,
                          env=dict(os.environ))


def rows(path) -> dict:
    with path.open() as stream:
        return {(float(row["ground_angle_deg"]), float(row["ground_velocity_rad_per_s"])): row
                for row in csv.DictReader(stream)}


def interrupted_study(output) -> tuple[int, str]:
    """The study, interrupted with Ctrl-C (SIGINT to its process group) once it has written a row."""
    process = subprocess.Popen([*STUDY, "--output", str(output)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, env=dict(os.environ), start_new_session=True)
    table = output / "gait_study.csv"
    deadline = time.monotonic() + 300.0
    while time.monotonic() < deadline and process.poll() is None:
        if table.exists() and len(table.read_text().splitlines()) >= 2:
            break
        time.sleep(0.2)
    ignored = signal_mask(process.pid, "SigIgn")  # said with the output: a study that ignores Ctrl-C
    os.killpg(process.pid, signal.SIGINT)
    text, _ = process.communicate(timeout=120)
    return process.returncode, f"{text}\n[SIGINT ignored by the study: {bool(ignored & (1 << (signal.SIGINT - 1)))}]"


def signal_mask(pid: int, field: str) -> int:
    """A process' signal mask from /proc (SigIgn, SigCgt, ...); 0 where it cannot be read."""
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(f"{field}:"):
                return int(line.split()[1], 16)
    except OSError:
        return 0
    return 0


def test_the_gait_study_resumes_after_ctrl_c_and_reproduces_the_flat_ground_walk(tmp_path):
    output = tmp_path / "study"
    code, text = interrupted_study(output)
    assert code == 130, text[-3000:]
    assert "run it again with the same --output to resume" in text
    written = rows(output / "gait_study.csv")
    assert 1 <= len(written) < 4, text[-3000:]  # what was done before Ctrl-C is on disk, whole

    resumed = study(output)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert f"{len(written)} already in" in resumed.stdout and f"{4 - len(written)} to walk" in resumed.stdout
    table = rows(output / "gait_study.csv")
    assert set(table) == {(45.0, 0.5), (45.0, 1.0), (60.0, 0.5), (60.0, 1.0)}
    assert all(table[key] == row for key, row in written.items())  # nothing walked twice
    assert all(row["outcome"] == "walks" for row in table.values()), table
    baseline = table[(60.0, 1.0)]  # the main job's walk: 99-100 % of eq. 9.13 per half-step
    assert float(baseline["distance_per_step_m"]) == pytest.approx(cycloid_half_step(0.08, math.radians(60.0)),
                                                                   rel=0.03)
    assert 0.150 < float(baseline["apex_m"]) < 0.162
    assert 0.13 < float(baseline["average_speed_m_per_s"]) < 0.16  # 96-98 % of eq. 9.13's speed
    for velocity in (0.5, 1.0):  # the thesis: Lambda and the step grow with the sweep angle
        assert float(table[(60.0, velocity)]["lambda_m"]) > float(table[(45.0, velocity)]["lambda_m"]) + 0.001
        assert float(table[(60.0, velocity)]["distance_per_step_m"]) > float(
            table[(45.0, velocity)]["distance_per_step_m"]) + 0.02
    assert float(baseline["average_speed_m_per_s"]) > 1.6 * float(table[(60.0, 0.5)]["average_speed_m_per_s"])
    assert 0.5 < float(baseline["cost_of_transport"]) < 3.0
    for picture in ("figures.png", "stability_region.png", "summary.json"):
        assert (output / picture).stat().st_size > 0
    assert "distance per step grows with the ground sweep angle: holds" in resumed.stdout

    again = study(output)
    assert again.returncode == 0, again.stderr
    assert "4 already in" in again.stdout and "0 to walk" in again.stdout
    assert rows(output / "gait_study.csv") == table

    recomputed = subprocess.run([*STUDY, "--output", str(output), "--from-recordings"], capture_output=True,
                                text=True, timeout=300, env=dict(os.environ))  # the jobs' recordings, measured again
    assert recomputed.returncode == 0, recomputed.stdout + recomputed.stderr
    assert "4 grid points measured again" in recomputed.stdout and "4 agree with gait_study.csv's rows" in recomputed.stdout
    again = rows(output / "gait_study_from_recordings.csv")
    assert set(again) == set(table) and all(again[key]["steps"] == table[key]["steps"] for key in table)
