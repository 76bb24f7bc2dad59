"""The one floor that sees both ROS messages and numpy arrays."""
