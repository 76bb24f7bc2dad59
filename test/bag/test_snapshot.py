"""Snapshot ring buffer and its ERROR-episode trigger (ROS-free)."""

from __future__ import annotations

import pytest

from omni_vehicle.bag.snapshot import ERROR_LEVEL, ErrorEpisodes, SnapshotBuffer

MS = 1_000_000


def test_buffer_keeps_exactly_the_last_window_of_log_time():
    buf = SnapshotBuffer(0.5)
    for i in range(100):  # 10 ms apart, 0 .. 990 ms
        buf.add("/a" if i % 2 else "/b", bytes([i]), i * 10 * MS)
    taken = buf.take()
    times = [m.log_time_ns for m in taken]
    assert times[0] == 490 * MS and times[-1] == 990 * MS
    assert times == sorted(times) and len(taken) == 51
    assert len(buf) == 0 and buf.bytes == 0 and buf.take() == []


def test_buffer_rejects_a_window_that_is_not_positive():
    with pytest.raises(ValueError, match="snapshot_duration_s must be > 0 s, got 0"):
        SnapshotBuffer(0.0)


def test_episodes_fire_once_per_error_episode_of_a_watched_status():
    ep = ErrorEpisodes()
    pod = "omni_vehicle/pod1/traction"
    assert not ep.update([(pod, 0), ("omni_vehicle/vehicle", 0)])
    assert not ep.update([("someone/else", ERROR_LEVEL)])  # not a suite status
    assert ep.update([(pod, ERROR_LEVEL)])  # episode 1 starts
    assert not ep.update([(pod, ERROR_LEVEL), ("omni_vehicle/vehicle", ERROR_LEVEL)])
    assert not ep.update([("omni_vehicle/vehicle", 0)])  # pod1 still ERROR (kept)
    assert not ep.update([(pod, 1)]) and not ep.active  # WARN: the episode ends
    assert ep.update([("omni_vehicle/vehicle", ERROR_LEVEL)])  # episode 2
