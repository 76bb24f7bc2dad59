"""The parts of the Foxglove bridge (:mod:`omni_vehicle.nodes.foxglove`) that need no ROS graph.

- :mod:`.teleop`: :class:`~.teleop.TeleopGate`, which client ``cmd_vel`` messages the bridge
  forwards (channel, decoding, motor limits, rate limit; an injected clock);
- :mod:`.messages`: ``foxglove.FrameTransforms`` and ``foxglove.SceneUpdate`` from the frame
  tree and the marker scene of :mod:`omni_vehicle.viz`;
- :mod:`.latest`: :class:`~.latest.LatestMessages`, the latest bytes of the topics the frames
  and the scene are drawn from, decoded only when drawn;
- :mod:`._cdr`: the joint positions of a serialized ``sensor_msgs/JointState``, read from the
  bytes of a ``raw=True`` subscription (private: not public API).

None of them needs an rclpy node or context (rclpy's deserializer is imported only to decode
a message); ``import foxglove`` inside this package is the Foxglove SDK
(absolute imports), not this package.
"""
