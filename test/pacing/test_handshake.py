"""LockstepGate and AnswerSync alone: answers matched by stamp, timeouts, stalls."""

import numpy as np
import pytest

from omni_vehicle.pacing import AnswerSync, LockstepGate, SyncAction

MS = 1_000_000
PERIOD = 10 * MS


def test_lockstep_gate_opens_for_the_answer_stamped_now_computed_for_the_published_beta():
    gate = LockstepGate()
    assert gate.released and gate.take() is None, "the first period runs without an answer"
    gate.consumed()
    assert gate.waiting
    beta = np.array([0.1, 0.2])
    assert not gate.offer(0, PERIOD, "late", beta, beta), "stamped for another period"
    assert not gate.offer(PERIOD, PERIOD, "old beta", np.array([0.1, 0.3]), beta)
    assert gate.waiting
    assert gate.offer(PERIOD, PERIOD, "answer", beta.copy(), beta)
    assert gate.released
    assert not gate.offer(PERIOD, PERIOD, "again", beta, beta), "one answer per period"
    assert gate.take() == "answer" and gate.take() is None
    gate.consumed()
    assert gate.offer(2 * PERIOD, 2 * PERIOD, "no positions"), "matched on the stamp alone"


def test_lockstep_gate_says_when_it_stalled_and_rearms_after_a_reset():
    gate = LockstepGate(stall_ns=1_000 * MS)
    assert not gate.stalled(0), "released: not waiting"
    gate.consumed()
    assert not gate.stalled(5_000 * MS)  # the first call while waiting starts the count
    assert not gate.stalled(5_999 * MS)
    assert gate.stalled(6_000 * MS) and gate.stalled(6_050 * MS)
    assert gate.offer(PERIOD, PERIOD, "answer")
    gate.consumed()
    assert not gate.stalled(7_000 * MS), "the answer cleared the count"
    assert gate.offer(2 * PERIOD, 2 * PERIOD, "held")
    gate.rearm()
    assert gate.waiting and gate.take() is None


def test_answer_sync_starts_on_a_recent_answer_and_steps_on_the_current_one():
    sync = AnswerSync(PERIOD)
    assert sync.timeout() is SyncAction.NONE, "not in sync: nothing to wait for"
    assert sync.answer(0, 5 * PERIOD) is SyncAction.NONE, "lagging more than two periods"
    assert sync.answer(6 * PERIOD, 5 * PERIOD) is SyncAction.NONE, "from the future"
    assert not sync.synced
    assert sync.answer(3 * PERIOD, 5 * PERIOD) is SyncAction.START
    assert sync.synced
    assert sync.answer(4 * PERIOD, 5 * PERIOD) is SyncAction.NONE
    assert sync.answer(5 * PERIOD, 5 * PERIOD) is SyncAction.STEP
    fresh = AnswerSync(PERIOD)
    assert fresh.answer(5 * PERIOD, 5 * PERIOD) is SyncAction.START_AND_STEP


def test_answer_sync_steps_on_timeouts_and_free_runs_after_three_missed_in_a_row():
    sync = AnswerSync(PERIOD)
    sync.answer(0, 0)
    assert [sync.timeout(), sync.timeout()] == [SyncAction.STEP, SyncAction.STEP]
    assert sync.missed == 2
    assert sync.answer(PERIOD, PERIOD) is SyncAction.STEP and sync.missed == 0
    assert [sync.timeout() for _ in range(3)] == [SyncAction.STEP, SyncAction.STEP,
                                                   SyncAction.LOST]
    assert not sync.synced and sync.timeout() is SyncAction.NONE


@pytest.mark.parametrize("kwargs, match", [({"period_ns": 0}, "period_ns must be > 0"),
                                           ({"max_missed": 0}, "max_missed must be >= 1")])
def test_answer_sync_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AnswerSync(**{"period_ns": PERIOD, **kwargs})
