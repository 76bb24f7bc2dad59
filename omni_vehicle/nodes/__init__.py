"""ROS 2 nodes of omni_vehicle: one thin Node subclass per file."""
