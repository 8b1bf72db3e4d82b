# The transforms of one publication on /tf or /tf_static.
geometry_msgs/TransformStamped[] transforms
