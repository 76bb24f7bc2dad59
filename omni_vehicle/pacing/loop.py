"""The plant's control loop: sim time in whole control periods, and what a period applies.

ROS-free: a model ``Simulator`` advanced ``steps_per_period`` fixed steps at a time, with the
command policy of the plant node around it:

- lockstep (a :class:`~omni_vehicle.pacing.LockstepGate`): a period runs only once released,
  and applies the command accepted for it as it starts;
- otherwise a :class:`~omni_vehicle.pacing.CommandWatchdog`: no valid command for the timeout
  of sim time -> the motors brake to zero speed (setpoints 0), said once; a command releases it;
- a model step that diverges (``FloatingPointError``) clears the wrench and brakes too.

Sim time is an integer count of nanoseconds that only moves forward (a reset included).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from omni_vehicle.pacing.handshake import LockstepGate
from omni_vehicle.pacing.watchdog import CommandWatchdog


class ControlLoop:
    """Advance a simulator in control periods under the plant's command policy.

    Parameters
    ----------
    sim : omni_vehicle.model.Simulator
        The model (stepped only here).
    steps_per_period : int
        Fixed steps of ``sim.dt_s`` per control period.
    period_ns : int
        One control period, ns.
    watchdog : CommandWatchdog
        Setpoint timeout on sim time; tripped = braking.
    gate : LockstepGate or None
        Lockstep handshake, or None (free-running under the watchdog).
    logger : logger
        ``info(str)`` / ``warning(str)`` (an rclpy logger, or any such object).
    warn : callable
        ``warn(key, text)``: a throttled, counted warning (``ThrottledWarnings.warn``).
    command_topic : str
        Named in the braking warning (``pod_setpoints`` or ``pod_torques``).
    """

    def __init__(self, sim, steps_per_period: int, period_ns: int, watchdog: CommandWatchdog,
                 gate: LockstepGate | None, logger, warn: Callable[[str, str], object],
                 command_topic: str = "pod_setpoints"):
        if steps_per_period < 1 or period_ns <= 0:
            raise ValueError(
                f"steps_per_period must be >= 1 and period_ns > 0, got {steps_per_period!r} "
                f"and {period_ns!r}")
        self._sim = sim
        self._steps = steps_per_period
        self._period_ns = period_ns
        self.watchdog = watchdog
        self.gate = gate
        self._logger = logger
        self._warn = warn
        self._topic = command_topic
        self._zeros = np.zeros(sim.vehicle.n_pods)
        self.t_ns = 0
        self.periods = 0
        self.out = None  # the last period's model outputs (None before it, or after a reset)
        self.model_failures = 0

    @property
    def braking(self) -> bool:
        """True while the motors brake (no valid command for the timeout, or a model failure)."""
        return self.watchdog.tripped

    def apply(self, kind: str, a: np.ndarray, b: np.ndarray) -> None:
        """Apply a command now: ``velocity`` (beta_dot, phi_dot) or ``torque`` (steer, wheel)."""
        if kind == "velocity":
            self._sim.set_setpoints(a, b)
        else:
            self._sim.set_torques(a, b)
        if self.watchdog.feed(self.t_ns):
            self._logger.info(f"{kind} commands received again: braking released")

    def advance(self, periods: int, after_period: Callable[[], object]) -> int:
        """Run up to ``periods`` control periods, calling ``after_period()`` after each one.

        Returns how many ran: fewer when lockstep waits for the controller's answer.
        """
        done = 0
        gate = self.gate
        while done < periods:
            if gate is not None:
                if not gate.released:
                    break
                command = gate.take()
                if command is not None:
                    self.apply(*command)
            elif self.watchdog.check(self.t_ns):
                self._sim.set_setpoints(self._zeros, self._zeros)
                self._logger.warning(
                    f"no valid {self._topic} for {self.watchdog.timeout_s:g} s of sim time: the "
                    "motors brake to zero speed"
                )
            try:
                self.out = self._sim.step(self._steps)
            except FloatingPointError as exc:
                self.model_failures += 1
                self._sim.set_wrench(np.zeros(3))
                self._sim.set_setpoints(self._zeros, self._zeros)
                self.watchdog.trip()
                self._warn("model", f"model step failed ({exc}): wrench cleared, motors braking")
            self.t_ns += self._period_ns
            self.periods += 1
            done += 1
            if gate is not None:
                gate.consumed()
            after_period()
        return done

    def reset(self) -> None:
        """The vehicle back to its initial state, wrench cleared; sim time keeps running."""
        self._sim.reset()
        self._sim.set_wrench(np.zeros(3))
        self.watchdog.reset(self.t_ns)
        self.out = None
        if self.gate is not None and self.periods > 0:
            self.gate.rearm()
