"""Log-time order for a recorder that takes its queues in batches, without rclpy.

The recorder takes everything queued on all its topics at once. A message received (DDS
receipt) before the moment a take started is, by then, either in a queue or already taken, so
the messages received before that cutoff are complete and can be written sorted by log time;
messages that arrived while the queues were being taken are held for the next batch. Written
this way, log times in a file never go backwards, across topics and batches, whatever order
the queues are taken in (rosbag2 writes in receipt order too).
"""

from __future__ import annotations

from typing import Any, NamedTuple


class Received(NamedTuple):
    log_time_ns: int
    received_ns: int
    item: Any


class LogTimeBatch:
    """Messages taken but not written yet; :meth:`ready` hands them over in log-time order."""

    def __init__(self) -> None:
        self._items: list[Received] = []

    def __len__(self) -> int:
        return len(self._items)

    def add(self, log_time_ns: int, received_ns: int, item: Any) -> None:
        """One taken message; ``received_ns`` is its receipt time on the cutoff's clock."""
        self._items.append(Received(int(log_time_ns), int(received_ns), item))

    def ready(self, cutoff_ns: int | None = None) -> list[Received]:
        """The messages received up to ``cutoff_ns`` (all for None), sorted by log time
        (then receipt); the others stay for the next call."""
        if cutoff_ns is None:
            ready, self._items = self._items, []
        else:
            ready = [m for m in self._items if m.received_ns <= cutoff_ns]
            self._items = [m for m in self._items if m.received_ns > cutoff_ns]
        ready.sort(key=lambda m: (m.log_time_ns, m.received_ns))
        return ready
