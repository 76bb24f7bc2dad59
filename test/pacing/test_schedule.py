"""RealTimeSchedule and RateMeter alone: exact steady times, no ROS graph.

Grid points every 10 ms of wall time from the anchor at 0; one control period is 10 ms of sim
time (real_time_factor 1) unless a test says otherwise.
"""

import math

import pytest

from omni_vehicle.pacing import Due, RateMeter, RealTimeSchedule

MS = 1_000_000
PERIOD = 10 * MS


class _Sim:
    """Sim time advanced by whatever the schedule says is due (as the plant node does)."""

    def __init__(self, schedule):
        self.schedule = schedule
        self.t_ns = 0

    def call_at(self, t_ms):
        due = self.schedule.due(int(t_ms * MS), self.t_ns)
        self.t_ns += due.periods * PERIOD
        return self.t_ns // PERIOD, self.schedule.overruns


def test_schedule_is_the_timer_grid_and_only_a_missed_grid_point_is_an_overrun():
    sim = _Sim(RealTimeSchedule(PERIOD, PERIOD, max_catch_up_s=1.0, anchor_ns=0))
    # The first call comes 9 ms late after grid point 1: the schedule starts at that point.
    assert sim.call_at(19.0) == (0, 0)
    # Calls up to 9.9 ms late after each next grid point do one period each, no overrun.
    assert sim.call_at(29.9) == (1, 0)
    assert sim.call_at(30.2) == (2, 0)
    assert sim.call_at(49.5) == (3, 0)
    assert sim.call_at(50.5) == (4, 0)
    # A call after two grid points (60 and 70 ms) does two periods: one overrun.
    assert sim.call_at(70.5) == (6, 1)
    # Nothing is due before the next grid point; the sim never runs ahead of the wall.
    assert sim.call_at(79.99) == (6, 1)
    assert sim.call_at(80.0) == (7, 1)
    assert sim.schedule.lost_ns == 0


def test_faster_than_real_time_advances_one_sim_period_per_wall_grid_point():
    """real_time_factor 5: a 2 ms wall grid, 10 ms of sim time per point."""
    schedule = RealTimeSchedule(2 * MS, PERIOD, max_catch_up_s=1.0, anchor_ns=1 * MS)
    assert schedule.due(1 * MS, 0) == Due(0)  # starts the schedule at the anchor
    assert schedule.due(3 * MS, 0) == Due(1, PERIOD)
    assert schedule.due(7 * MS + 1, PERIOD) == Due(2, 2 * PERIOD)
    assert schedule.overruns == 1


def test_a_backlog_beyond_max_catch_up_is_dropped_and_counted_as_lost():
    sim = _Sim(RealTimeSchedule(PERIOD, PERIOD, max_catch_up_s=0.05, anchor_ns=0))
    assert sim.call_at(0.0) == (0, 0)
    due = sim.schedule.due(200 * MS, sim.t_ns)  # 20 periods due, 5 may be caught up
    assert due == Due(5, 20 * PERIOD, 15 * PERIOD)
    sim.t_ns += due.periods * PERIOD
    assert sim.schedule.lost_ns == 15 * PERIOD and sim.schedule.overruns == 1
    # The schedule moved on by the dropped time: the next grid point is one period again.
    assert sim.call_at(210.0) == (6, 1)
    assert sim.schedule.lost_ns == 15 * PERIOD


def test_at_least_one_period_is_caught_up_with_a_zero_max_catch_up():
    schedule = RealTimeSchedule(PERIOD, PERIOD, max_catch_up_s=0.0)
    schedule.due(0, 0)
    assert schedule.due(30 * MS, 0) == Due(1, 3 * PERIOD, 2 * PERIOD)


def test_restart_starts_from_the_last_grid_point_with_nothing_due():
    """A lockstep plant that waited for its controller restarts: waiting is not lag."""
    sim = _Sim(RealTimeSchedule(PERIOD, PERIOD, max_catch_up_s=1.0, anchor_ns=0))
    sim.call_at(0.0)
    sim.schedule.restart(95 * MS, sim.t_ns)  # 95 ms waited, no period ran
    assert sim.call_at(99.0) == (0, 0)
    assert sim.call_at(100.0) == (1, 0)
    assert sim.schedule.overruns == 0 and sim.schedule.lost_ns == 0


@pytest.mark.parametrize("kwargs, match", [
    ({"wall_period_ns": 0}, "wall_period_ns must be a positive whole number"),
    ({"period_ns": 2.5}, "period_ns must be a positive whole number"),
    ({"max_catch_up_s": -1.0}, "max_catch_up_s must be >= 0"),
    ({"max_catch_up_s": math.nan}, "max_catch_up_s must be >= 0"),
])
def test_schedule_rejects_bad_periods(kwargs, match):
    args = {"wall_period_ns": PERIOD, "period_ns": PERIOD, "max_catch_up_s": 1.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        RealTimeSchedule(**args)


def test_rate_meter_measures_over_half_second_windows():
    meter = RateMeter(now_ns=0)
    assert math.isnan(meter.measure(100 * MS, 1_000 * MS))  # window too short: no value yet
    assert meter.measure(500 * MS, 2_500 * MS) == pytest.approx(5.0)
    assert meter.measure(600 * MS, 9_999 * MS) == pytest.approx(5.0)  # kept until 1.0 s
    assert meter.measure(1_000 * MS, 3_000 * MS) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="window_ns must be > 0"):
        RateMeter(0, window_ns=0)
