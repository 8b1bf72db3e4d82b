"""The robot walking on the simulated test bench (the treadmill world, motion capture, bench_control,
bench_log; thesis ch. 11): it stays in the safe zone for 30 s of walking and the belt settles at its
walking speed; the bench's log is written whole: from the first capture on (the simulation waits
for bench_log to listen), one line per capture frame, none lost."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow


def test_the_robot_walks_30_s_on_the_treadmill_centred_and_the_belt_settles_at_its_speed(tmp_path):
    from clhero_harness.bench_trials import CaptureProbe, centring_run
    from clhero_harness.sim_session import SimulatedRobot

    with SimulatedRobot(real_time_factor=0.0, overrides=["sim_control_interface.world=treadmill"], bench=True,
                        bench_log_folder=tmp_path, log_dir=tmp_path / "logs") as robot:
        probe = CaptureProbe(robot.context)
        try:
            robot.stand_up()
            centring = centring_run(robot, probe, cycles=15)  # 31 s of the tripod
        finally:
            probe.close()
    assert centring.walked_s >= 30.0
    assert centring.largest_distance_ahead_m < 0.6 and centring.largest_distance_aside_m < 0.3  # the safe zone
    assert centring.largest_distance_ahead_m < 0.05  # and centred: within 5 cm
    assert centring.belt_to_walking == pytest.approx(1.0, abs=0.03)
    assert 0.1 < centring.walking_speed_mps < 0.2  # Table 8.5's gait: about 0.156 m/s
    log = (tmp_path / "bench.txt").read_text().splitlines()
    assert log[1].split() == ["time_s", "robot_x_m", "robot_y_m", "robot_speed_mps", "belt_speed_mps", "error_m"]
    assert len(log) > 30 * 120 and not (tmp_path / "bench.txt.partial").exists()
    times = [float(line.split()[0]) for line in log[2:]]
    assert times[0] <= 0.02, f"the log starts at {times[0]:.3f} s of sim time: bench_log listened late"
    longest = max(later - earlier for earlier, later in zip(times, times[1:]))
    assert longest < 0.015, f"a gap of {longest * 1000:.0f} ms in the log: a capture frame lost"  # 5 or 10 ms apart
    assert probe.lost_captures() == 0
