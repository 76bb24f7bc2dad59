"""Playback protocol of the replay, without rclpy: which message is due at a pacing time.

:class:`PlaybackClock` maps a pacing clock (steady wall time or the node clock, in ns) to bag
time, with pause, resume, a rate that can change at any moment and seek. Each change re-anchors
the mapping at the time it happens, so the bag time is continuous across it and the timing
after a change follows the new state from that point on (as ``ros2 bag play`` does):

    bag(T) = anchor_bag + (T - anchor_pacing) * rate      (running)
    bag(T) = anchor_bag                                   (paused)

:class:`Playback` walks a sorted list of log times with that clock: :meth:`Playback.due` gives
the messages whose log time has come, :meth:`Playback.play_next` one message while paused,
:meth:`Playback.seek` jumps to the first message at or after a bag time; the end of playback is
the last message or the ``playback_duration_s`` / ``playback_until_s`` limit, whichever comes
first. :func:`keyboard_actions` turns terminal bytes into the keys ``ros2 bag play`` knows.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence


class PlaybackClock:
    """Bag time at a pacing-clock time, with pause, run-time rate and seek.

    Parameters
    ----------
    bag_start_ns : int
        Bag time at which playback starts (the bag start plus any offset).
    rate : float
        Bag seconds per pacing second, > 0.
    paused : bool
        Start paused (``start_paused``).

    Raises
    ------
    ValueError
        If ``rate`` is not > 0.
    """

    def __init__(self, bag_start_ns: int, rate: float = 1.0, paused: bool = False):
        _check_rate(rate)
        self._anchor_bag_ns = int(bag_start_ns)
        self._anchor_pacing_ns: int | None = None
        self._rate = float(rate)
        self._paused = bool(paused)

    @property
    def started(self) -> bool:
        """True once :meth:`start` has been called."""
        return self._anchor_pacing_ns is not None

    @property
    def paused(self) -> bool:
        return self._paused

    @property
    def rate(self) -> float:
        return self._rate

    def start(self, now_ns: int) -> None:
        """Playback begins at pacing time ``now_ns`` (idempotent)."""
        if self._anchor_pacing_ns is None:
            self._anchor_pacing_ns = int(now_ns)

    def bag_time_ns(self, now_ns: int) -> int:
        """The bag time being played at pacing time ``now_ns``."""
        if self._anchor_pacing_ns is None or self._paused:
            return self._anchor_bag_ns
        return self._anchor_bag_ns + int((int(now_ns) - self._anchor_pacing_ns) * self._rate)

    def _reanchor(self, now_ns: int, bag_ns: int | None = None) -> None:
        if self._anchor_pacing_ns is None:  # not started: only the bag anchor moves
            if bag_ns is not None:
                self._anchor_bag_ns = int(bag_ns)
            return
        self._anchor_bag_ns = self.bag_time_ns(now_ns) if bag_ns is None else int(bag_ns)
        self._anchor_pacing_ns = int(now_ns)

    def pause(self, now_ns: int) -> None:
        """Stop bag time at its value at ``now_ns``."""
        if not self._paused:
            self._reanchor(now_ns)
            self._paused = True

    def resume(self, now_ns: int) -> None:
        """Let bag time run again from where it stopped."""
        if self._paused:
            self._paused = False
            if self._anchor_pacing_ns is not None:
                self._anchor_pacing_ns = int(now_ns)

    def set_rate(self, rate: float, now_ns: int) -> None:
        """Change the rate from ``now_ns`` on (the bag time so far is kept)."""
        _check_rate(rate)
        self._reanchor(now_ns)
        self._rate = float(rate)

    def jump(self, bag_ns: int, now_ns: int) -> None:
        """Bag time becomes ``bag_ns`` at ``now_ns`` (seek, play_next, loop)."""
        self._reanchor(now_ns, bag_ns)


def _check_rate(rate: float) -> None:
    if not float(rate) > 0.0:
        raise ValueError(f"rate must be > 0, got {rate}")


class Playback:
    """Which of a bag's messages are due, paced by a :class:`PlaybackClock`.

    Parameters
    ----------
    log_times_ns : sequence of int
        Log times of the messages to play, non-decreasing.
    bag_start_ns : int
        Bag time at which playback starts (messages before it are not in ``log_times_ns``).
    rate, paused
        See :class:`PlaybackClock`.
    end_ns : int, optional
        Last bag time played (``playback_duration_s`` / ``playback_until_s``); None: the bag end.
    loop : bool
        Start again from ``bag_start_ns`` after the last message.
    """

    def __init__(self, log_times_ns: Sequence[int], bag_start_ns: int, rate: float = 1.0,
                 paused: bool = False, end_ns: int | None = None, loop: bool = False):
        times = list(log_times_ns)
        if any(b < a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError("log_times_ns must be non-decreasing")
        self._end = len(times) if end_ns is None else bisect.bisect_right(times, end_ns)
        self.times = times[: self._end]
        self.bag_start_ns = int(bag_start_ns)
        self.clock = PlaybackClock(bag_start_ns, rate, paused)
        self.loop = bool(loop)
        self.index = 0

    @property
    def finished(self) -> bool:
        """True when every message has been played (never with ``loop`` and messages)."""
        return self.index >= len(self.times) and not (self.loop and self.times)

    def due(self, now_ns: int) -> range:
        """Indices of the messages due at pacing time ``now_ns``, advancing past them.

        Starts the clock at the first call. With ``loop``, after the last message the
        playback starts again at ``now_ns`` (the next call plays from the first message).
        """
        self.clock.start(now_ns)
        first = self.index
        if self.clock.paused:
            return range(first, first)
        bag_ns = self.clock.bag_time_ns(now_ns)
        self.index = bisect.bisect_right(self.times, bag_ns, lo=first)
        played = range(first, self.index)
        if self.loop and self.times and self.index >= len(self.times):
            self.index = 0
            self.clock.jump(self.bag_start_ns, now_ns)
        return played

    def play_next(self, now_ns: int) -> int | None:
        """While paused: the index of the next message (bag time moves to it); else None.

        None too when nothing is left to play.
        """
        if not self.clock.paused or self.index >= len(self.times):
            return None
        self.clock.start(now_ns)
        index = self.index
        self.index += 1
        self.clock.jump(self.times[index], now_ns)
        if self.loop and self.index >= len(self.times):
            self.index = 0
            self.clock.jump(self.bag_start_ns, now_ns)
        return index

    def seek(self, bag_ns: int, now_ns: int, origin_ns: int | None = None) -> int:
        """Continue from the first message at or after bag time ``bag_ns``; return its index.

        ``origin_ns`` (default ``bag_start_ns``) is the time the error message counts from.

        Raises
        ------
        ValueError
            If ``bag_ns`` is after the last message to play (nothing changes then).
        """
        if not self.times or bag_ns > self.times[-1]:
            origin = self.bag_start_ns if origin_ns is None else int(origin_ns)
            last = (self.times[-1] - origin) * 1e-9 if self.times else 0.0
            raise ValueError(f"seek to {(bag_ns - origin) * 1e-9:.3f} s is beyond "
                             f"the last message to play ({last:.3f} s)")
        self.index = bisect.bisect_left(self.times, bag_ns)
        # the message at the seek time is due at once, not one tick later
        self.clock.jump(max(int(bag_ns), self.bag_start_ns), now_ns)
        return self.index


#: Terminal input -> action, as ``ros2 bag play`` binds them (space, right arrow, up, down).
KEYS = {
    b" ": "toggle_paused",
    b"\x1b[C": "play_next",
    b"\x1b[A": "faster",
    b"\x1b[B": "slower",
}
#: Rate factor of one up / down key press (``ros2 bag play`` changes the rate by 10 %).
RATE_STEP = 1.1


def keyboard_actions(data: bytes) -> list[str]:
    """The actions in bytes read from a terminal in cbreak mode; other keys are ignored."""
    actions = []
    i = 0
    while i < len(data):
        for key, action in KEYS.items():
            if data.startswith(key, i):
                actions.append(action)
                i += len(key)
                break
        else:
            i += 3 if data.startswith(b"\x1b[", i) else 1
    return actions


def status_line(bag_time_ns: int, bag_start_ns: int, rate: float, paused: bool,
                played: int, total: int) -> str:
    """The one status line of the terminal controls (rewritten in place with ``\\r``)."""
    state = "paused " if paused else "running"
    return (f"[{state}] bag time {bag_time_ns * 1e-9:.3f} "
            f"(+{(bag_time_ns - bag_start_ns) * 1e-9:.3f} s)  rate {rate:.3g}  "
            f"{played}/{total} messages")
