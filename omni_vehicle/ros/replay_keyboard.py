"""The replay's keyboard controls, as ``ros2 bag play``'s: keys on a terminal, one status line.

With stdin a terminal (and ``keyboard_controls``), space pauses and resumes, the right arrow
plays the next message, up and down change the rate by 10 %, and one status line on stderr
shows the bag time. The key decoding and the line are ROS-free (``keyboard_actions`` and
``status_line`` of :mod:`omni_vehicle.bag.playback`).

:class:`ReplayKeyboard` is a mix-in of :class:`omni_vehicle.nodes.replay.ReplayNode`: it uses the
node's ``playback``, ``pause``, ``resume``, ``play_next``, ``bag_time_ns``, ``published`` and
the ``rate`` parameter, and restores the terminal when the node is destroyed.
"""

from __future__ import annotations

import os
import select
import sys

from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter

from omni_vehicle.bag.playback import RATE_STEP, keyboard_actions, status_line


class ReplayKeyboard:
    """Terminal keys and status line of the replay node (see the module docstring)."""

    _terminal = None  # (fd, saved termios attributes, output stream) while enabled

    def enable_keyboard(self, fd: int, out=sys.stderr) -> bool:
        """Read keys from terminal ``fd`` (cbreak mode) and show one status line on ``out``."""
        try:
            import termios
            import tty

            saved = termios.tcgetattr(fd)
            tty.setcbreak(fd)
        except (ImportError, OSError) as err:
            self.get_logger().warning(f"keyboard controls unavailable: {err}")
            return False
        self._terminal = (fd, saved, out)
        self._key_timer = self.create_timer(0.05, self._on_keys,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        out.write("replay: space pause/resume, right arrow next message, up/down rate\n")
        return True

    def _on_keys(self) -> None:
        fd, _, out = self._terminal
        try:
            data = b""
            while select.select([fd], [], [], 0.0)[0]:
                chunk = os.read(fd, 64)
                if not chunk:
                    break
                data += chunk
            for action in keyboard_actions(data):
                if action == "toggle_paused":
                    _ = self.resume() or self.pause()
                elif action == "play_next":
                    self.play_next()
                else:
                    rate = self.playback.clock.rate * (RATE_STEP if action == "faster"
                                                       else 1.0 / RATE_STEP)
                    self.set_parameters([Parameter("rate", value=min(max(rate, 0.001),
                                                                     1000.0))])
            clock = self.playback.clock
            out.write("\r" + status_line(self.bag_time_ns(), self._bag_start_ns, clock.rate,
                                         clock.paused, self.published, len(self._queue))
                      + "\x1b[K")
            out.flush()
        except Exception as err:  # noqa: BLE001 - a timer callback never raises
            self.get_logger().error(f"keyboard controls: {err}", throttle_duration_sec=5.0)

    def destroy_node(self) -> None:
        """Restore the terminal, then destroy the node."""
        if self._terminal is not None:
            import termios

            fd, saved, out = self._terminal
            self._terminal = None
            try:
                termios.tcsetattr(fd, termios.TCSADRAIN, saved)
                out.write("\n")
            except (OSError, ValueError):
                pass
        super().destroy_node()
