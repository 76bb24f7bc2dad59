"""The recorder's controls: ``~/pause``, ``~/resume``, ``~/split_bagfile``, ``~/snapshot``.

As ``ros2 bag record``'s services, but ``std_srvs/srv/Trigger`` (``rosbag2_interfaces`` is not on
PyPI; docs/recording.md). Snapshot mode keeps the last ``snapshot_duration_s`` of log time in a
:class:`omni_vehicle.bag.snapshot.SnapshotBuffer` and writes it as one split file on request or,
with ``snapshot_on_error``, at each suite diagnostics ERROR episode
(:class:`omni_vehicle.bag.snapshot.ErrorEpisodes`).

:class:`RecorderControls` is a mix-in of :class:`omni_vehicle.nodes.recorder.RecorderNode`: it
uses the node's ``writer``, ``config``, ``paused``, ``_snapshot``, ``_episodes``,
``_take_batch`` and ``_fail``, and keeps the services out of the node's data path.
"""

from __future__ import annotations

from pathlib import Path

from rclpy.serialization import deserialize_message
from std_srvs.srv import Trigger

from omni_vehicle.bag import BagError


def _diagnostic_array():
    from diagnostic_msgs.msg import DiagnosticArray

    return DiagnosticArray


class RecorderControls:
    """Services and snapshot writing of the recorder node (see the module docstring)."""

    def _create_control_services(self) -> None:
        for name, handler in (("~/pause", self._on_pause), ("~/resume", self._on_resume),
                              ("~/split_bagfile", self._on_split),
                              ("~/snapshot", self._on_snapshot)):
            self.create_service(Trigger, name, handler)

    def _statuses(self, data: bytes) -> list[tuple[str, int]]:
        try:
            msg = deserialize_message(data, _diagnostic_array())
        except Exception as err:  # noqa: BLE001 - a bad message never stops recording
            self.get_logger().warning(f"snapshot_on_error: unreadable diagnostics ({err})",
                                      throttle_duration_sec=5.0)
            return []
        return [(s.name, s.level[0] if isinstance(s.level, bytes) else int(s.level))
                for s in msg.status]

    # ------------------------------------------------------------------ services
    def write_snapshot(self, reason: str = "requested") -> Path | None:
        """Write the snapshot buffer as one bag file; return it (None if the buffer is empty).

        Raises
        ------
        ValueError
            If snapshot mode is off.
        """
        if self._snapshot is None:
            raise ValueError("snapshot mode is off (snapshot_duration_s is 0): nothing written")
        messages = self._snapshot.take()
        if not messages:
            self.get_logger().warning(f"snapshot ({reason}): no message in the last "
                                      f"{self.config.snapshot_duration_s} s, nothing written")
            return None
        try:
            for m in messages:
                self.writer.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
            path = self.writer.split()
        except BagError as err:
            self._fail(str(err))
            return None
        self.snapshots.append(path)
        span = (messages[-1].log_time_ns - messages[0].log_time_ns) * 1e-9
        self.get_logger().info(f"snapshot ({reason}): {len(messages)} messages over {span:.3f} s "
                               f"written to {path}")
        return path

    def _on_pause(self, request, response):
        self._take_batch()  # what was received before the call is kept
        response.success = not self._closed
        response.message = "paused" if not self.paused else "already paused"
        self.paused = True
        self.get_logger().info("recording paused")
        return response

    def _on_resume(self, request, response):
        self._take_batch()  # what was received during the pause is dropped
        response.success = not self._closed
        response.message = "resumed" if self.paused else "not paused"
        self.paused = False
        self.get_logger().info(f"recording resumed ({self.dropped_while_paused} messages "
                               "dropped while paused so far)")
        return response

    def _on_split(self, request, response):
        self._take_batch()
        try:
            finished = self.writer.split()
        except BagError as err:
            self._fail(str(err))
            finished = None
        response.success = finished is not None
        response.message = (f"finished {finished}" if finished is not None else
                            "not split: the current file holds no message"
                            if not self._closed else f"not recording: {self.error}")
        self.get_logger().info(f"split_bagfile: {response.message}")
        return response

    def _on_snapshot(self, request, response):
        self._take_batch()
        try:
            path = self.write_snapshot()
        except ValueError as err:
            self.get_logger().error(f"~/snapshot refused: {err}")
            response.success, response.message = False, str(err)
            return response
        response.success = path is not None
        response.message = str(path) if path is not None else "no message to snapshot"
        return response
