"""The replay's pacing protocol (ROS-free): pause, resume, run-time rate, seek, play_next, ends."""

from __future__ import annotations

import subprocess
import sys

import pytest

from omni_vehicle.bag.playback import (
    Playback,
    PlaybackClock,
    keyboard_actions,
    status_line,
)

MS = 1_000_000
B0 = 1_000_000 * MS  # bag start
TIMES = [B0 + i * 100 * MS for i in range(10)]  # a message every 100 ms


def test_clock_maps_pacing_time_at_rate_from_its_start():
    clock = PlaybackClock(B0, rate=2.0)
    assert clock.bag_time_ns(5 * MS) == B0  # not started: the start
    clock.start(10 * MS)
    assert clock.bag_time_ns(60 * MS) == B0 + 100 * MS


def test_pause_freezes_bag_time_and_resume_continues_from_it():
    clock = PlaybackClock(B0)
    clock.start(0)
    clock.pause(300 * MS)
    assert clock.bag_time_ns(10_000 * MS) == B0 + 300 * MS
    clock.resume(10_000 * MS)
    assert clock.bag_time_ns(10_050 * MS) == B0 + 350 * MS


def test_rate_change_keeps_bag_time_and_applies_from_that_point():
    clock = PlaybackClock(B0, rate=1.0)
    clock.start(0)
    clock.set_rate(4.0, 200 * MS)
    assert clock.bag_time_ns(200 * MS) == B0 + 200 * MS  # continuous
    assert clock.bag_time_ns(300 * MS) == B0 + 600 * MS  # 100 ms at 4x
    with pytest.raises(ValueError, match="rate must be > 0, got 0"):
        clock.set_rate(0.0, 300 * MS)


def test_due_plays_each_message_once_when_its_time_has_come():
    play = Playback(TIMES, B0)
    assert list(play.due(0)) == [0]
    assert list(play.due(99 * MS)) == []
    assert list(play.due(250 * MS)) == [1, 2]
    assert list(play.due(10_000 * MS)) == list(range(3, 10))
    assert play.finished


def test_pause_stops_output_and_resume_continues_from_the_same_message():
    play = Playback(TIMES, B0)
    assert list(play.due(0)) == [0]
    assert list(play.due(150 * MS)) == [1]
    play.clock.pause(160 * MS)
    assert list(play.due(5_000 * MS)) == []
    play.clock.resume(5_000 * MS)
    assert list(play.due(5_000 * MS + 39 * MS)) == []  # message 2 is at 200 ms: 40 ms to go
    assert list(play.due(5_000 * MS + 40 * MS)) == [2]


def test_play_next_sends_exactly_one_and_only_while_paused():
    play = Playback(TIMES, B0, paused=True)
    assert list(play.due(0)) == []
    assert play.play_next(1 * MS) == 0
    assert play.play_next(2 * MS) == 1
    assert list(play.due(1_000 * MS)) == []  # still paused: nothing else
    assert play.clock.bag_time_ns(1_000 * MS) == TIMES[1]  # bag time moved to the message
    play.clock.resume(1_000 * MS)
    assert play.play_next(1_001 * MS) is None
    assert list(play.due(1_100 * MS)) == [2]


@pytest.mark.parametrize("seek_ms, first", [(0, 0), (250, 3), (300, 3), (900, 9)])
def test_seek_lands_on_the_first_message_at_or_after_the_time(seek_ms, first):
    play = Playback(TIMES, B0)
    play.due(0)
    assert play.seek(B0 + seek_ms * MS, 50 * MS) == first
    at_once = list(play.due(50 * MS))
    assert at_once == ([first] if TIMES[first] == B0 + seek_ms * MS else [])
    wait_ns = TIMES[first] - (B0 + seek_ms * MS)  # bag time to the landing message
    assert (at_once + list(play.due(50 * MS + wait_ns)))[0] == first


def test_seek_beyond_the_end_is_refused_and_changes_nothing():
    play = Playback(TIMES, B0)
    play.due(0)
    play.due(150 * MS)
    with pytest.raises(ValueError, match=r"seek to 1\.500 s is beyond the last message .*0\.900"):
        play.seek(B0 + 1500 * MS, 160 * MS)
    assert play.index == 2
    assert list(play.due(200 * MS)) == [2]


def test_end_limit_and_loop():
    play = Playback(TIMES, B0, end_ns=B0 + 350 * MS)
    play.due(0)
    assert [0, *play.due(10_000 * MS)] == [0, 1, 2, 3] and play.finished
    loop = Playback(TIMES[:3], B0, loop=True)
    assert list(loop.due(0)) == [0]
    assert list(loop.due(200 * MS)) == [1, 2]
    assert not loop.finished and loop.index == 0
    assert list(loop.due(200 * MS)) == [0]  # next pass starts where the last one ended
    assert list(loop.due(300 * MS)) == [1]


def test_keyboard_bytes_become_actions_and_the_status_is_one_line():
    keys = b" \x1b[C\x1b[A\x1b[Bx\x1b[D "
    assert keyboard_actions(keys) == ["toggle_paused", "play_next", "faster", "slower",
                                      "toggle_paused"]
    line = status_line(B0 + 1500 * MS, B0, 1.5, True, 3, 10)
    assert "\n" not in line and "paused" in line and "+1.500 s" in line and "3/10" in line


def test_playback_modules_do_not_import_rclpy():
    code = ("import sys, omni_vehicle.bag.playback, omni_vehicle.bag.snapshot, "
            "omni_vehicle.bag.topic_filter, omni_vehicle.bag.batch; "
            "assert 'rclpy' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
