"""The CLHeRo's description and conventions (geometry, leg shapes, angles, leg commands, the drive law) and the small ROS helpers every clhero package builds on."""
