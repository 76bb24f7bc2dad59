"""ControlLoop alone: periods, the setpoint watchdog's brake, lockstep, model failures, reset.

A recording stand-in replaces the model simulator (the policy is what is tested here; the
model has its own tests), with a logger that keeps its lines.
"""

import numpy as np
import pytest

from omni_vehicle.pacing import CommandWatchdog, ControlLoop, LockstepGate

MS = 1_000_000
PERIOD = 10 * MS


class _Vehicle:
    n_pods = 4


class _Sim:
    vehicle = _Vehicle()

    def __init__(self):
        self.calls = []
        self.fail_next = False

    def set_setpoints(self, a, b):
        self.calls.append(("setpoints", tuple(a), tuple(b)))

    def set_torques(self, a, b):
        self.calls.append(("torques", tuple(a), tuple(b)))

    def set_wrench(self, w):
        self.calls.append(("wrench", tuple(w)))

    def step(self, steps):
        if self.fail_next:
            self.fail_next = False
            raise FloatingPointError("diverged")
        self.calls.append(("step", steps))
        return f"out{len(self.calls)}"

    def reset(self):
        self.calls.append(("reset",))


class _Log:
    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(("info", text))

    def warning(self, text):
        self.lines.append(("warning", text))


def _loop(timeout_s=0.05, gate=None):
    sim, log, warned = _Sim(), _Log(), []
    loop = ControlLoop(sim, 10, PERIOD, CommandWatchdog(timeout_s), gate, log,
                       lambda key, text: warned.append((key, text)))
    return loop, sim, log, warned


def test_periods_advance_sim_time_and_call_back_after_each():
    loop, sim, _, _ = _loop(timeout_s=0.0)
    seen = []
    assert loop.advance(3, lambda: seen.append((loop.t_ns, loop.periods))) == 3
    assert seen == [(PERIOD, 1), (2 * PERIOD, 2), (3 * PERIOD, 3)]
    assert sim.calls == [("step", 10)] * 3 and loop.out == "out3"


def test_no_command_for_the_timeout_brakes_once_and_a_command_releases_it():
    loop, sim, log, _ = _loop(timeout_s=0.05)
    loop.advance(5, lambda: None)  # t = 0 .. 40 ms at the start of each period: alive
    assert not loop.braking and ("setpoints", (0.0,) * 4, (0.0,) * 4) not in sim.calls
    loop.advance(2, lambda: None)  # at 50 ms exactly still alive; at 60 ms it trips
    assert loop.braking
    assert sim.calls[-2] == ("setpoints", (0.0,) * 4, (0.0,) * 4)
    assert log.lines == [("warning", "no valid pod_setpoints for 0.05 s of sim time: the "
                                     "motors brake to zero speed")]
    loop.advance(3, lambda: None)
    assert len(log.lines) == 1, "said once"
    loop.apply("torque", np.ones(4), np.ones(4))
    assert not loop.braking and sim.calls[-1][0] == "torques"
    assert log.lines[-1] == ("info", "torque commands received again: braking released")


def test_lockstep_runs_a_period_only_once_released_and_applies_its_command_first():
    gate = LockstepGate()
    loop, sim, _, _ = _loop(gate=gate)
    assert loop.advance(3, lambda: None) == 1, "the first period, then it waits"
    assert gate.offer(PERIOD, loop.t_ns, ("velocity", np.zeros(4), np.full(4, 2.0)))
    assert loop.advance(3, lambda: None) == 1
    assert sim.calls[-2:] == [("setpoints", (0.0,) * 4, (2.0,) * 4), ("step", 10)]
    loop.advance(200, lambda: None)
    assert not loop.braking, "lockstep waits for its answer instead of braking"


def test_a_model_failure_clears_the_wrench_and_brakes():
    loop, sim, _, warned = _loop(timeout_s=0.0)
    loop.apply("velocity", np.ones(4), np.ones(4))
    sim.fail_next = True
    assert loop.advance(1, lambda: None) == 1 and loop.t_ns == PERIOD
    assert loop.model_failures == 1 and loop.braking
    assert sim.calls[-2:] == [("wrench", (0.0,) * 3), ("setpoints", (0.0,) * 4, (0.0,) * 4)]
    assert warned == [("model", "model step failed (diverged): wrench cleared, motors braking")]


def test_reset_keeps_time_running_and_rearms_lockstep():
    gate = LockstepGate()
    loop, sim, _, _ = _loop(timeout_s=0.05, gate=gate)
    loop.advance(1, lambda: None)
    assert gate.offer(PERIOD, PERIOD, ("velocity", np.zeros(4), np.zeros(4)))
    loop.reset()
    assert sim.calls[-2:] == [("reset",), ("wrench", (0.0,) * 3)]
    assert loop.t_ns == PERIOD and loop.out is None and loop.watchdog.age_ns(PERIOD) == 0
    assert gate.waiting and gate.take() is None, "the held answer was for the old state"


def test_bad_periods_are_refused():
    with pytest.raises(ValueError, match="steps_per_period must be >= 1"):
        ControlLoop(_Sim(), 0, PERIOD, CommandWatchdog(0.0), None, _Log(), print)
