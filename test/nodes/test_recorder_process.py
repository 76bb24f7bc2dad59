"""The recorder as its own process: SIGKILL then recover, SIGINT/SIGTERM, unwritable output."""

from __future__ import annotations

import signal
import sys

import pytest
from harness import NodeProcess, spin_until

pytest.importorskip("rclpy")

from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402

from omni_vehicle.bag import BagError, BagReader, recover_bag  # noqa: E402

TOPIC = "/recorder_process_test"


def recorder_command(bag_dir, *params: str) -> list[str]:
    """``python -m omni_vehicle.nodes.recorder --ros-args ...`` recording :data:`TOPIC`."""
    args = [sys.executable, "-m", "omni_vehicle.nodes.recorder", "--ros-args",
            "-p", f"topics:=[{TOPIC}]", "-p", f"output:={bag_dir}",
            "-p", "discovery_period_s:=0.05"]
    for param in params:
        args += ["-p", param]
    return args


class Source:
    """A node publishing numbered Twists (linear.x = index) on demand."""

    def __init__(self, executor, ros_context):
        import rclpy

        self.node = rclpy.create_node("recorder_process_source", context=ros_context)
        self.pub = self.node.create_publisher(Twist, TOPIC, 1000)
        self.count = 0
        executor.add_node(self.node)

    def publish(self, n: int) -> None:
        for _ in range(n):
            msg = Twist()
            msg.linear.x = float(self.count)
            self.pub.publish(msg)
            self.count += 1


def indices(bag_dir) -> list[int]:
    """The ``linear.x`` indices recorded in ``bag_dir``, in order."""
    return [int(deserialize_message(m.data, Twist).linear.x)
            for m in BagReader(bag_dir).messages([TOPIC])]


def readable_count(bag_dir) -> int:
    """Messages readable right now from the (unfinished) bag, 0 if nothing is there yet."""
    try:
        return BagReader(bag_dir).message_count
    except BagError:
        return 0


def wait_connected(executor, source, proc) -> None:
    def ready() -> bool:
        assert proc.alive(), proc.output()
        return source.pub.get_subscription_count() >= 1

    spin_until(executor, ready, 20.0, "the recorder process to subscribe")


def test_sigkill_loses_at_most_the_last_flush_period(executor, ros_context, tmp_path):
    bag_dir = tmp_path / "killed"
    source = Source(executor, ros_context)
    with NodeProcess(recorder_command(bag_dir, "flush_period_s:=0.2"),
                     tmp_path / "recorder.log") as proc:
        wait_connected(executor, source, proc)
        # Matched on both ends before counting: the first messages prove the data path.
        spin_until(executor, lambda: (source.publish(1), readable_count(bag_dir) >= 1)[1],
                   20.0, "a first message on disk")
        for _ in range(5):
            source.publish(40)
            executor.spin_once(timeout_sec=0.01)
        flushed = source.count
        spin_until(executor, lambda: readable_count(bag_dir) == flushed, 10.0,
                   f"{flushed} messages flushed to disk")
        source.publish(100)  # these may or may not be flushed before the kill
        proc.stop(signal.SIGKILL)
    assert not BagReader(bag_dir).complete  # no summary, no footer, no metadata.yaml
    result = recover_bag(bag_dir)
    recovered = result["message_count"]
    print(f"SIGKILL: {flushed} flushed before the kill, {source.count} published, "
          f"{recovered} recovered")
    assert flushed <= recovered <= source.count
    assert indices(bag_dir) == list(range(recovered))  # a gap-free prefix
    with Reader(bag_dir) as reader:  # rosbags reads the recovered bag unchanged
        assert sum(1 for _ in reader.messages()) == recovered
    assert BagReader(bag_dir).complete


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_closes_the_bag_cleanly(executor, ros_context, tmp_path, sig):
    bag_dir = tmp_path / "stopped"
    source = Source(executor, ros_context)
    with NodeProcess(recorder_command(bag_dir, "compression:=lz4"),
                     tmp_path / "recorder.log") as proc:
        wait_connected(executor, source, proc)
        spin_until(executor, lambda: (source.publish(1), readable_count(bag_dir) >= 1)[1],
                   20.0, "a first message on disk")
        source.publish(50)
        spin_until(executor, lambda: readable_count(bag_dir) == source.count, 10.0,
                   "every message flushed")
        status = proc.stop(sig)
        output = proc.log_path.read_text(errors="replace")
    assert status == 0, output
    assert "Traceback" not in output
    assert (bag_dir / "metadata.yaml").is_file()
    assert BagReader(bag_dir).complete
    with Reader(bag_dir) as reader:
        assert reader.message_count == source.count
    assert indices(bag_dir) == list(range(source.count))


@pytest.mark.parametrize("case", ["unwritable", "bad_type"])
def test_start_up_errors_are_one_clear_line(tmp_path, case):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    if case == "unwritable":
        argv, expected = recorder_command(blocker / "bag"), "cannot create bag directory"
    else:
        argv, expected = recorder_command(tmp_path / "bag", "chunk_size:=big"), "chunk_size"
    with NodeProcess(argv, tmp_path / "recorder.log") as proc:
        proc.proc.wait(timeout=30)
        status = proc.stop()
        output = proc.log_path.read_text(errors="replace")
    assert status == 2
    assert "Traceback" not in output
    errors = [line for line in output.splitlines() if "error" in line]
    assert len(errors) == 1 and expected in errors[0], output
