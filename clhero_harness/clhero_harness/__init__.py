"""Rigs around the simulated CLHeRo: SimulatedRobot, the walk report, the gait study."""
