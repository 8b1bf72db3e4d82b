"""The walk report puts its world on the simulation, and its plot shows the terrain: the height
map under the trajectory and the ground under the chassis next to the hip height (flat floor:
neither)."""

from __future__ import annotations

import pytest

from clhero_harness import walk_report
from clhero_sim_control.rendering import body_states
from clhero_harness.sim_session import LegSample, PoseSample
from clhero_sim_control.terrain import FlatWorld, StepWorld


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """plot() on a short walk across x = 0..1.2 m; the figure it would write."""
    figures = []
    monkeypatch.setattr(walk_report, "write_figure_atomically", lambda figure, path, dpi: figures.append(figure))
    poses = [PoseSample(0.1 * i, 0.1 * i, 0.0, 0.15, 0.0, 0.0, 0.0) for i in range(13)]
    legs = [LegSample(0.1 * i, (0.0,) * 6, (0.0,) * 6, (0.0,) * 6) for i in range(13)]

    def draw(world):
        walk_report.plot(tmp_path / "plot.png", poses, legs, [("alternating_tripod", 0.0, 1.2)], world=world)
        return figures.pop()

    return draw


def test_a_terrain_is_drawn_under_the_trajectory_and_under_the_chassis(drawn):
    figure = drawn(StepWorld(height_m=0.1, start_m=0.6))
    trajectory, _, height = figure.axes[:3]
    assert trajectory.collections, "no height map under the trajectory"
    ground = [line for line in height.get_lines() if line.get_label() == "ground under the chassis centre"]
    assert len(ground) == 1
    heights_mm = [float(value) for value in ground[0].get_ydata()]
    assert heights_mm == pytest.approx([0.0] * 6 + [100.0] * 7)  # onto the step at x = 0.6 m


def test_flat_floor_draws_no_terrain(drawn):
    figure = drawn(FlatWorld())
    trajectory, _, height = figure.axes[:3]
    assert not trajectory.collections
    assert [line.get_label() for line in height.get_lines()] == ["hip height"]


def test_the_report_sets_the_legs_and_the_world_and_never_renders_in_the_simulation():
    assert walk_report.simulation_overrides("c200", "slope:angle_deg=20") == [
        "sim_control_interface.leg_shape=c200", "sim_control_interface.world=slope:angle_deg=20"]


def test_recorded_joint_states_are_drawn_with_the_newest_pose_not_after_them():
    poses = [(0.0, (0.0, 0.0, 0.1), (1.0, 0.0, 0.0, 0.0)), (0.02, (0.01, 0.0, 0.1), (1.0, 0.0, 0.0, 0.0))]
    joints = [(-0.02, (0.0,) * 6, (0.0,) * 6), (0.0, (1.0,) * 6, (0.0,) * 6), (0.019, (2.0,) * 6, (0.0,) * 6),
              (0.02, (3.0,) * 6, (0.001,) * 6)]
    states = body_states(poses, joints)
    assert [state.time for state in states] == [0.0, 0.019, 0.02]  # none before the first pose
    assert [state.position[0] for state in states] == [0.0, 0.0, 0.01]  # the newest pose not after each
    assert states[-1].leg_angles == (3.0,) * 6 and states[-1].compressions == (0.001,) * 6


def test_a_bad_world_is_refused_before_anything_starts(capsys):
    with pytest.raises(SystemExit) as refused:
        walk_report.main(["--world", "step:height_m=2"])
    assert refused.value.code == 2
    assert "--world: height_m must be within [0.005, 0.5], got 2" in capsys.readouterr().err
