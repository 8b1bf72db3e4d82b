"""Mapping (thesis ch. 10): scan registration, a pose graph and an occupancy grid built from the
laser and the leg odometry, the SLAM node and the map saver (docs/mapping.md)."""
