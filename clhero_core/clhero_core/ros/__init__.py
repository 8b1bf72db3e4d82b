"""The small ROS helpers every clhero node shell uses, one concept a module."""
