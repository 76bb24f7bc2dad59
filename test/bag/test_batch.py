"""The recorder's log-time batches (ROS-free): sorted within, held back across a cutoff."""

from __future__ import annotations

from omni_vehicle.bag.batch import LogTimeBatch


def test_a_batch_comes_out_in_log_time_order_whatever_order_the_queues_were_taken_in():
    batch = LogTimeBatch()
    for topic, times in (("/b", (20, 40)), ("/a", (10, 30, 50))):  # taken topic by topic
        for t in times:
            batch.add(t, t, (topic, t))
    assert [m.item for m in batch.ready(100)] == [("/a", 10), ("/b", 20), ("/a", 30),
                                                  ("/b", 40), ("/a", 50)]
    assert len(batch) == 0


def test_messages_received_after_the_cutoff_wait_for_the_next_batch():
    batch = LogTimeBatch()
    batch.add(30, 30, "late on /a")  # received while /b was being taken
    batch.add(20, 20, "/b")
    assert [m.item for m in batch.ready(25)] == ["/b"]
    batch.add(26, 26, "next")
    assert [m.item for m in batch.ready(40)] == ["next", "late on /a"]
    batch.add(5, 50, "sim time")
    assert [m.log_time_ns for m in batch.ready()] == [5]  # None: everything (at close)
