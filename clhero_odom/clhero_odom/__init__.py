"""clhero_odom: leg odometry (not written yet)."""
