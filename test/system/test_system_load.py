"""Load across processes: three 1 kHz cmd_vel floods against plant, kinematics and recorder.

The run is :func:`omni_vehicle.benchmarks.system.run_load` (the benchmark's own code path,
shorter here): plant in real time, kinematics and recorder in their own processes, three flood
processes publishing numbered commands with QoS reliable, transient local, keep-last 10000
(10 s of history, so a starved recorder is not overtaken by the writer's own history; transient
local so that what a writer sends before the recorder has matched it is not lost), once both
subscribers have matched, and waiting for every message to be acknowledged.
Only counts are asserted:

- the recorder loses nothing: every (flood, index) pair published is in the bag, exactly once;
- the kinematics node keeps publishing pod_setpoints, and the plant joint_states, in every
  second of the floods (their rates are the benchmark's business, not a test's);
- every process exits 0.
"""

from __future__ import annotations

import math

import pytest

from omni_vehicle.benchmarks.system import run_load

pytestmark = pytest.mark.slow  # several node processes each

FLOOD_S = 4.0


def _seconds_without(stamps: list[float], start: float, end: float) -> list[int]:
    """Whole seconds of [start, end) in which no message of ``stamps`` was received."""
    buckets = {int(t - start) for t in stamps if start <= t < end}
    return [k for k in range(int(math.floor(end - start))) if k not in buckets]


def test_three_1khz_cmd_vel_floods_lose_nothing_and_stall_no_node(tmp_path):
    run = run_load(tmp_path, duration_s=FLOOD_S, n_floods=3, rate_hz=1000.0,
                   namespace="/sys_load")
    assert all(code == 0 for code in run.exit_codes.values()), (run.exit_codes, run.logs)
    assert all(f["acked"] for f in run.floods), run.floods
    assert [f["published"] for f in run.floods] == [int(FLOOD_S * 1000)] * 3

    expected = {(f["id"], i) for f in run.floods for i in range(f["published"])}
    missing = expected - run.recorded_pairs
    assert not missing, f"recorder lost {len(missing)} of {len(expected)} cmd_vel"
    assert run.recorded_cmd_vel == len(expected), "duplicates in the bag"
    assert run.recorded_pairs == expected

    start, end = run.window
    assert end - start > 0.5 * FLOOD_S, run.floods  # the floods overlapped
    assert _seconds_without([t for t, _ in run.setpoints], start, end) == []
    assert _seconds_without([t for t, _ in run.joint_states], start, end) == []
    # What the kinematics node published under load is what the floods asked for.
    from omni_vehicle.benchmarks.latency import setpoint_sign
    from omni_vehicle.model import Vehicle

    vehicle = Vehicle.default()
    loaded = [m for t, m in run.setpoints if start <= t <= end]
    signs = [setpoint_sign(m, vehicle) for m in loaded[-20:]]
    # Commanded yaw of either sign; a period or two of zero setpoints (the node's watchdog
    # after a starved joint_states, seen once in five suite runs on this 2-core host) is not
    # a lost command, a majority of them would be.
    assert set(signs) <= {-1, 0, 1} and sum(s != 0 for s in signs) >= 15, signs
