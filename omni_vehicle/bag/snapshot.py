"""Snapshot mode of the recorder, without rclpy: a time-window ring buffer and its trigger.

:class:`SnapshotBuffer` keeps the messages of the last ``duration_s`` of log time (as
``ros2 bag record --snapshot-mode`` keeps its cache); :meth:`SnapshotBuffer.take` hands them over
in log-time order and empties the buffer, so consecutive snapshots never overlap.
:class:`ErrorEpisodes` is the automatic trigger: an episode starts when one of the watched
diagnostic statuses turns ERROR while none was, and ends when none is ERROR any more; each start
is one snapshot.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable
from typing import NamedTuple

#: ``diagnostic_msgs/DiagnosticStatus`` ERROR level.
ERROR_LEVEL = 2


class BufferedMessage(NamedTuple):
    topic: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int | None


class SnapshotBuffer:
    """The messages of the last ``duration_s`` of log time.

    A message is kept while its log time is >= the newest log time minus ``duration_s``.
    Messages are expected in non-decreasing log time (the recorder writes batches sorted).

    Parameters
    ----------
    duration_s : float
        Length of the window in s of log time, > 0.

    Raises
    ------
    ValueError
        If ``duration_s`` is not > 0.
    """

    def __init__(self, duration_s: float):
        if not float(duration_s) > 0.0:
            raise ValueError(f"snapshot_duration_s must be > 0 s, got {duration_s}")
        self.duration_ns = int(float(duration_s) * 1e9)
        self._items: deque[BufferedMessage] = deque()
        self.bytes = 0

    def __len__(self) -> int:
        return len(self._items)

    def add(self, topic: str, data: bytes, log_time_ns: int,
            publish_time_ns: int | None = None) -> None:
        """Keep one message; drop those that fell out of the window."""
        self._items.append(BufferedMessage(topic, data, int(log_time_ns), publish_time_ns))
        self.bytes += len(data)
        horizon = int(log_time_ns) - self.duration_ns
        items = self._items
        while items and items[0].log_time_ns < horizon:
            self.bytes -= len(items.popleft().data)

    def take(self) -> list[BufferedMessage]:
        """Every message in the window, oldest first; the buffer is empty afterwards."""
        items = list(self._items)
        self._items.clear()
        self.bytes = 0
        return items


def is_suite_status(name: str) -> bool:
    """True for the suite's traction (``.../pod<i>/traction``) and vehicle statuses."""
    return name.endswith("/traction") or name == "omni_vehicle/vehicle"


class ErrorEpisodes:
    """Rising edges of "some watched status is ERROR".

    Parameters
    ----------
    watched : callable
        ``watched(name) -> bool``: which status names count (default: the suite's traction
        and vehicle statuses).
    """

    def __init__(self, watched: Callable[[str], bool] = is_suite_status):
        self._watched = watched
        self._in_error: set[str] = set()

    @property
    def active(self) -> bool:
        """True during an episode."""
        return bool(self._in_error)

    def update(self, statuses: Iterable[tuple[str, int]]) -> bool:
        """Take one diagnostics array as ``(name, level)`` pairs; True if an episode starts.

        A status missing from the array keeps its last level.
        """
        was = self.active
        for name, level in statuses:
            if not self._watched(name):
                continue
            if int(level) == ERROR_LEVEL:
                self._in_error.add(name)
            else:
                self._in_error.discard(name)
        return self.active and not was
