"""ReceiptClock: the sim time at a message's receipt is the last /clock received before it."""

import pytest

from omni_vehicle.bag.receipt_clock import ReceiptClock

MS = 1_000_000


class FakeMonotonic:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_a_message_gets_the_value_of_the_last_clock_received_before_it():
    clock = ReceiptClock()
    assert clock.sim_at(5 * MS) is None and not clock.started
    clock.add(10 * MS, 1000 * MS)
    clock.add(20 * MS, 1010 * MS)
    assert clock.sim_at(15 * MS) == 1000 * MS
    assert clock.sim_at(20 * MS) == 1010 * MS  # received at the same instant: that clock
    assert clock.sim_at(99 * MS) == 1010 * MS
    assert clock.sim_at(5 * MS) == 1000 * MS  # before the first: the recording starts there


def test_clocks_received_out_of_order_are_kept_in_receipt_order():
    clock = ReceiptClock()
    clock.add(10 * MS, 1 * MS)
    clock.add(30 * MS, 3 * MS)
    clock.add(20 * MS, 2 * MS)  # a second publisher's receipt, delivered late
    assert [clock.sim_at(t * MS) for t in (15, 25, 35)] == [1 * MS, 2 * MS, 3 * MS]


def test_old_receipts_are_forgotten_in_blocks_beyond_twice_the_history():
    clock = ReceiptClock(history_s=1.0)
    for k in range(30):  # one clock every 100 ms for 3 s
        clock.add(k * 100 * MS, k * MS)
    assert len(clock) < 30
    assert clock.sim_at(2900 * MS) == 29 * MS
    assert clock.sim_at(2000 * MS) == 20 * MS  # the last second is always there


def test_first_clock_says_the_held_messages_are_due_and_hands_them_over_in_order():
    clock = ReceiptClock()
    clock.hold("a")
    clock.hold("b")
    assert clock.held == 2
    assert clock.add(10 * MS, 7 * MS) is True
    assert clock.take_held() == ["a", "b"] and clock.held == 0
    assert clock.add(20 * MS, 8 * MS) is False  # not the first any more


def test_first_clock_without_held_messages_is_not_a_flush():
    clock = ReceiptClock()
    assert clock.add(10 * MS, 7 * MS) is False


def test_gives_up_waiting_for_a_clock_after_the_timeout_on_the_injected_clock():
    mono = FakeMonotonic()
    clock = ReceiptClock(early_timeout_s=1.0, monotonic=mono)
    assert not clock.give_up_due()  # nothing held: nothing to give up
    clock.hold("a")
    assert not clock.give_up_due()  # starts the timeout
    mono.t += 1.0
    assert not clock.give_up_due() and not clock.gave_up
    mono.t += 0.01
    assert clock.give_up_due() and clock.gave_up


def test_gives_up_when_too_many_messages_are_held():
    clock = ReceiptClock(early_limit=3, monotonic=FakeMonotonic())
    for item in "ab":
        clock.hold(item)
    assert not clock.give_up_due()
    clock.hold("c")
    assert clock.give_up_due()


def test_known_receipts_decide_whether_the_clock_queue_must_be_taken_again():
    clock = ReceiptClock()
    assert clock.needs_update(1)
    clock.mark_known(50 * MS)
    assert not clock.needs_update(50 * MS) and clock.needs_update(50 * MS + 1)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"history_s": 0.0}, "history_s must be > 0"),
    ({"early_limit": 0}, "early_limit must be >= 1"),
    ({"early_timeout_s": -1.0}, "early_timeout_s must be >= 0"),
])
def test_bad_settings_are_refused_naming_the_rule(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ReceiptClock(**kwargs)
