"""clhero_odom: leg odometry (filled by a later issue)."""
