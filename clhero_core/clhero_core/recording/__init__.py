"""Recordings of the robot's topics in MCAP with ROS 2 message encoding (CDR), the format rosbag2
uses by default: written so that ROS tools, Foxglove, PlotJuggler and the `rosbags` library open
them as they are, read back here even when the recorder died mid-run (docs/recording.md).

Plain Python over the `mcap` library: no rclpy (the recorder node and the analyses are the shells).
"""
