"""Gait pattern nodes, each written with the Clhero_robot library."""
