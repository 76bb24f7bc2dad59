"""CommandWatchdog alone: trips once after the timeout, a command releases it."""

import math
import subprocess
import sys

import pytest

from omni_vehicle.pacing import CommandWatchdog

MS = 1_000_000


def test_trips_once_strictly_after_the_timeout_and_a_command_releases_it():
    dog = CommandWatchdog(0.5)
    assert not dog.check(500 * MS) and not dog.expired(500 * MS)  # exactly the timeout: alive
    assert dog.check(501 * MS) and dog.tripped and dog.expired(501 * MS)
    assert not dog.check(900 * MS), "said once"
    assert dog.tripped
    assert dog.feed(1_000 * MS), "the command releases it"
    assert not dog.tripped and not dog.feed(1_010 * MS)
    assert dog.age_ns(1_110 * MS) == 100 * MS and dog.last_ns == 1_010 * MS
    assert dog.check(1_511 * MS)


def test_zero_timeout_never_trips_and_the_timeout_can_change_at_run_time():
    dog = CommandWatchdog(0.0)
    assert not dog.check(10**15) and not dog.expired(10**15)
    dog.timeout_s = 0.1
    assert dog.check(10**15)
    with pytest.raises(ValueError, match="timeout_s must be >= 0, got -1"):
        dog.timeout_s = -1.0
    with pytest.raises(ValueError, match="timeout_s must be >= 0"):
        CommandWatchdog(math.inf)


def test_stamp_then_release_is_a_command_whose_time_is_known_later():
    """The kinematics node: an unstamped cmd_vel releases at once, is timed at the next tick."""
    dog = CommandWatchdog(0.2)
    assert dog.check(300 * MS)
    assert dog.release() and not dog.tripped
    assert dog.expired(300 * MS), "still old until stamped"
    dog.stamp(310 * MS)
    assert not dog.expired(500 * MS) and dog.expired(511 * MS)


def test_trip_and_reset():
    """A model failure trips it (brake); a reset restarts the count untripped."""
    dog = CommandWatchdog(0.5)
    dog.trip()
    assert dog.tripped and not dog.check(10**12), "already tripped: no second notice"
    dog.reset(2_000 * MS)
    assert not dog.tripped and dog.age_ns(2_000 * MS) == 0
    assert dog.feed(2_100 * MS) is False


def test_pacing_does_not_import_rclpy():
    code = ("import sys, omni_vehicle.pacing; "
            "assert 'rclpy' not in sys.modules, 'rclpy imported'")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr

