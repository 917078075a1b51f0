# A batch of transforms, as tf2 publishes them on /tf and /tf_static.
# Field definitions as upstream Jazzy tf2_msgs (ros2/geometry2); this comment is ours.
geometry_msgs/TransformStamped[] transforms
