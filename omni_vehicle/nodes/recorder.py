"""Recorder node: topics -> rosbag2 bag directory with MCAP storage (``ros2 bag record -s mcap``).

Raw subscriptions hand the serialized CDR bytes to :class:`omni_vehicle.bag.BagWriter` unchanged;
the log time of each message is its receive time: the DDS receive stamp (system clock) on the
wall clock; with ``use_sim_time`` the sim time at that receipt, i.e. the value of the last
``/clock`` received before the message (a raw ``/clock`` subscription of the recorder gives the
clock's receipts), so log times do not depend on when the recorder got to run; messages received
before the first ``/clock`` are held and logged at it (at the node clock if none comes in 1 s).
The publish time is the writer's source stamp. The recorder process takes what has queued on all
topics at once and then waits ``batch_period_s`` (on an event a stop request sets), so a flood
costs one wake-up per batch; each batch is written in log-time order
(:mod:`omni_vehicle.bag.batch`), so log times in a file never go backwards.
Each topic is subscribed with a QoS every publisher matches (reliable and
transient local only where all publishers offer them, as rosbag2 does). With ``topics`` empty,
every topic in the graph is recorded and the graph is polled every ``discovery_period_s`` for
new ones. SIGINT, SIGTERM or shutdown close the bag (summary, indexes, ``metadata.yaml``); after
SIGKILL, ``omni-vehicle bag recover <bag>`` restores everything flushed (at most
``flush_period_s`` is lost). A write error (disk full) stops recording with one clear message.

Controls, as ``ros2 bag record`` (``std_srvs/srv/Trigger`` services, since
``rosbag2_interfaces`` is not on PyPI; see docs/recording.md): ``topics_regex`` and
``exclude_regex`` beside the lists (:mod:`omni_vehicle.bag.topic_filter`); ``start_paused``,
``~/pause``, ``~/resume`` (messages received while paused are dropped); ``~/split_bagfile``;
snapshot mode (``snapshot_duration_s`` > 0: only the last seconds are kept in memory and written
as one split file by ``~/snapshot`` or, with ``snapshot_on_error``, at each suite diagnostics
ERROR episode; :mod:`omni_vehicle.bag.snapshot`).

Usage::

    omni-vehicle recorder --ros-args -p topics:="[joint_states, odom]" -p output:=run1
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from omni_vehicle.bag import BagError, BagWriter
from omni_vehicle.bag.batch import LogTimeBatch
from omni_vehicle.bag.receipt_clock import ReceiptClock
from omni_vehicle.bag.snapshot import ErrorEpisodes, SnapshotBuffer
from omni_vehicle.bag.topic_filter import TopicFilter
from omni_vehicle.ros._cdr import clock_ns_from_cdr
from omni_vehicle.ros.conversions import MessageError
from omni_vehicle.ros.msgtypes import import_message_type
from omni_vehicle.ros.qos import qos_from_policies, qos_to_dict
from omni_vehicle.ros.recorder_controls import RecorderControls
from omni_vehicle.ros.recorder_discovery import RecorderDiscovery
from omni_vehicle.ros.recording_params import RecorderConfig, declare_recorder_parameters
from omni_vehicle.ros.runner import run_node
from omni_vehicle.ros.take import take_queued

__all__ = [
    "RecorderConfig",
    "RecorderNode",
    "import_message_type",  # re-exported: moved to omni_vehicle.ros.msgtypes
    "main",
    "qos_from_policies",  # re-exported: moved to omni_vehicle.ros.qos
    "qos_to_dict",
    "spin",
]

# Most queued messages taken in one subscription callback (see RecorderNode._drain_all).
_DRAIN_LIMIT = 500


class RecorderNode(RecorderDiscovery, RecorderControls, Node):
    """Records topics into a rosbag2/MCAP bag; see the module docstring.

    Attributes
    ----------
    config : RecorderConfig
        The validated parameters.
    writer : omni_vehicle.bag.BagWriter
        The open bag.
    stopped : rclpy.task.Future
        Completes (with the reason) when recording stops on a write error.
    error : str or None
        Why recording stopped, if it did.

    Raises
    ------
    ValueError
        For an invalid parameter.
    omni_vehicle.bag.BagError
        If the output cannot be created.
    """

    def __init__(self, node_name: str = "recorder", **kwargs: Any):
        super().__init__(node_name, **kwargs)
        try:
            self._setup()
        except BaseException:
            Node.destroy_node(self)  # nothing to close yet: no bag was opened
            raise

    def _setup(self) -> None:
        self.config = declare_recorder_parameters(self)
        self._explicit = {self.resolve_topic_name(t) for t in self.config.topics}
        self._diagnostics_topic = self.resolve_topic_name("diagnostics")
        if self.config.snapshot_on_error and self._explicit:
            self._explicit.add(self._diagnostics_topic)
        # The exclude list applies when no topic is listed (as before topics_regex existed).
        self._filter = TopicFilter(
            self._explicit, self.config.topics_regex,
            () if self._explicit else self.config.exclude, self.config.exclude_regex)
        self.writer = BagWriter(
            self.config.output,
            compression=self.config.compression,
            chunk_size=self.config.chunk_size,
            flush_period_s=self.config.flush_period_s,
            max_bagfile_size=self.config.max_bagfile_size,
            max_bagfile_duration_s=self.config.max_bagfile_duration_s,
            fsync=self.config.fsync,
        )
        self._recorded: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._closed = False
        self.error: str | None = None
        self.stopped = Future()
        self._start_s = time.monotonic()
        self._warned_missing = False
        self._drain_enabled = True
        # The batch being taken, written in log-time order (omni_vehicle.bag.batch).
        self._batch = LogTimeBatch()
        #: Set when recording ends; the recorder process waits on it between batches.
        self.wake = threading.Event()
        self.paused = self.config.start_paused
        #: Messages dropped because the recorder was paused.
        self.dropped_while_paused = 0
        #: Messages dated and handed on (written, buffered for a snapshot, or dropped paused).
        self.messages_taken = 0
        self._snapshot = (SnapshotBuffer(self.config.snapshot_duration_s)
                          if self.config.snapshot_duration_s > 0.0 else None)
        self._episodes = ErrorEpisodes() if self.config.snapshot_on_error else None
        #: Files written by snapshots, in order.
        self.snapshots: list[Path] = []
        # Flushing and discovery run on wall time: with use_sim_time the node clock may stand
        # still (no /clock yet, paused simulation) while topics appear and data must reach disk.
        # Sim time: a message's log time is the sim time at its DDS receipt, the value of the
        # last /clock received before it (exact and repeatable, whatever the recorder's own
        # scheduling delay). The clock's receipts come from a raw subscription of our own.
        # Holds (topic, data, publish time) received before any /clock (bag.receipt_clock).
        self._receipts = ReceiptClock()
        self._clock_sub = None
        if self.get_clock().ros_time_is_active:
            self._clock_sub = self.create_subscription(
                ClockMsg,
                "/clock",
                self._on_clock,
                QoSProfile(
                    history=HistoryPolicy.KEEP_LAST,
                    depth=self.config.qos_depth,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                ),
                raw=True,
            )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._flush_timer = self.create_timer(self.config.flush_period_s, self._on_flush_timer,
                                              clock=steady)
        self._discovery_timer = self.create_timer(self.config.discovery_period_s, self.discover,
                                                  clock=steady)
        self._create_control_services()
        mode = (f", snapshot mode: last {self.config.snapshot_duration_s} s"
                if self._snapshot is not None else "")
        paused = ", paused (call ~/resume)" if self.paused else ""
        self.get_logger().info(
            f"recording to {self.writer.path} ({self.config.compression}){mode}{paused}")
        self.discover()

    # ------------------------------------------------------------------ data
    def _on_message(self, topic: str, data: bytes, info: Any) -> None:
        if self._closed:
            return
        try:
            received_ns = info.get("received_timestamp") if isinstance(info, dict) else None
            if not received_ns:
                log_time_ns = self.get_clock().now().nanoseconds
            elif self._wall_log_time:
                log_time_ns = received_ns  # the DDS receive time, on the system clock
            else:
                log_time_ns = self._sim_at(topic, data, received_ns)
            publish_time_ns = info.get("source_timestamp") if isinstance(info, dict) else None
            if log_time_ns is None:  # before the first /clock: held until its value is known
                self._receipts.hold((topic, data, publish_time_ns))
                self._write_early_if_stale()
                return
            self._batch.add(log_time_ns, received_ns or time.time_ns(),
                            (topic, data, publish_time_ns))
        except BagError as err:
            self._fail(str(err))
        except Exception as err:  # noqa: BLE001 - a subscription callback never raises
            self.get_logger().error(f"dropping a message on {topic}: {err}",
                                    throttle_duration_sec=5.0)

    # ------------------------------------------------------------------ sim time at receipt
    def _on_clock(self, data: bytes, info: Any) -> None:
        self._add_clock(data, info)
        self._drain_clock()

    def _add_clock(self, data: bytes, info: Any) -> None:
        received_ns = info.get("received_timestamp") if isinstance(info, dict) else None
        try:
            sim_ns = clock_ns_from_cdr(data)
        except MessageError as err:
            self.get_logger().warning(f"/clock ignored: {err}", throttle_duration_sec=5.0)
            return
        if not received_ns:
            return
        if self._receipts.add(received_ns, sim_ns):
            self._write_early(sim_ns)  # the messages held for the first clock

    def _drain_clock(self) -> None:
        """Take every queued /clock; afterwards all received before the call are known."""
        if self._clock_sub is None:
            return
        started_ns = time.time_ns()
        try:
            for data, info in take_queued(self._clock_sub):
                self._add_clock(data, info)
        except Exception as err:  # noqa: BLE001 - rclpy internals changed: the executor takes
            self.get_logger().warning(f"/clock draining failed ({err})", throttle_duration_sec=5.0)
            return
        self._receipts.mark_known(started_ns)

    def _sim_at(self, topic: str, data: bytes, received_ns: int) -> int:
        """Sim time when DDS received a message: the last /clock received before it."""
        if topic == self.resolve_topic_name("/clock"):
            try:
                return clock_ns_from_cdr(data)  # a recorded clock is logged at its own time
            except MessageError:
                pass
        if self._receipts.needs_update(received_ns):
            self._drain_clock()  # a /clock may have arrived just before this message
        # Received before the first /clock the recorder saw: the recording's time starts with
        # its clock, so such messages are logged at that first clock; until it has arrived
        # they are held (None), so that the result never depends on when the recorder ran.
        sim_ns = self._receipts.sim_at(received_ns)
        if sim_ns is not None:
            return sim_ns
        if self._clock_sub is None or self._receipts.gave_up:
            return self.get_clock().now().nanoseconds
        return None

    def _write_early(self, log_time_ns: int) -> None:
        """Write the messages held before the first /clock, at ``log_time_ns``."""
        early = self._receipts.take_held()
        try:
            for topic, data, publish_time_ns in early:
                self._store(topic, data, log_time_ns, publish_time_ns)
        except BagError as err:
            self._fail(str(err))

    def _write_early_if_stale(self) -> None:
        """No /clock for a while (none published?): stop holding, log at the node clock."""
        if self._receipts.give_up_due():
            self.get_logger().warning(
                "use_sim_time but no /clock received: logging messages at the node clock"
            )
            self._write_early(self.get_clock().now().nanoseconds)

    @property
    def _wall_log_time(self) -> bool:
        """True on the wall clock: messages carry their DDS receive time (exact whatever the
        recorder's scheduling delay); on sim time, the sim time at that receipt."""
        return not self.get_clock().ros_time_is_active

    @property
    def batch_period_s(self) -> float:
        """Wait of the recorder process after a take; see the parameter."""
        return self.config.batch_period_s

    def _drain_all(self) -> None:
        """Take the messages already queued on every topic without going back to the executor.

        The classic executor takes one message per wait and rebuilds its wait set in Python
        each time (about 0.15 ms); taking the queues here costs a fraction of that, so a
        backlog shrinks instead of overflowing the queue, and with ``batch_period_s`` the
        process wakes once per batch rather than once per message.
        """
        if self._closed or not self._drain_enabled:
            return
        try:
            for topic, sub in list(self._recorded.items()):
                if sub is None:
                    continue
                for data, info in take_queued(sub, _DRAIN_LIMIT):
                    self._on_message(topic, data, info)
                    if self._closed:
                        return
        except Exception as err:  # noqa: BLE001 - rclpy internals changed: use the executor
            self._drain_enabled = False
            self.get_logger().warning(f"queue draining disabled ({err}); the executor delivers "
                                      "every message instead")

    def _take_batch(self, first: tuple | None = None) -> None:
        """Take ``first`` and everything queued, and write it in log-time order.

        The messages received before the take started are written sorted by log time, later
        ones wait for the next batch (:mod:`omni_vehicle.bag.batch`): log times in the file
        never go backwards, across topics and batches.
        """
        if self._closed:
            return
        cutoff_ns = time.time_ns()
        if first is not None:
            self._on_message(*first)
        self._drain_all()
        self._write_batch(cutoff_ns)

    def _write_batch(self, cutoff_ns: int | None = None) -> None:
        """Write the batch's messages received up to ``cutoff_ns`` (all for None)."""
        if not len(self._batch):
            return
        try:
            for log_time_ns, _, (topic, data, publish_time_ns) in self._batch.ready(cutoff_ns):
                self._store(topic, data, log_time_ns, publish_time_ns)
                if self._closed:
                    return
        except BagError as err:
            self._fail(str(err))

    def _store(self, topic: str, data: bytes, log_time_ns: int,
               publish_time_ns: int | None) -> None:
        """One dated message, in log-time order: dropped (paused), buffered or written."""
        self.messages_taken += 1
        if self.paused:
            self.dropped_while_paused += 1
            return
        if self._snapshot is None:
            self.writer.write(topic, data, log_time_ns, publish_time_ns)
            return
        self._snapshot.add(topic, data, log_time_ns, publish_time_ns)
        if self._episodes is not None and topic == self._diagnostics_topic:
            statuses = self._statuses(data)
            if statuses and self._episodes.update(statuses):
                names = ", ".join(name for name, level in statuses if level == 2)
                self.write_snapshot(f"ERROR on {names}")

    def _on_flush_timer(self) -> None:
        self._take_batch()
        if self._receipts.held:
            self._write_early_if_stale()
        try:
            self.writer.flush_if_due()
        except BagError as err:
            self._fail(str(err))

    def _stop_ros(self) -> None:
        for timer in (self._flush_timer, self._discovery_timer):
            timer.cancel()
        for sub in self._recorded.values():
            self.destroy_subscription(sub)
        self._recorded = {name: None for name in self._recorded}

    def _fail(self, reason: str) -> None:
        if self._closed:
            return
        self._closed = True
        self.wake.set()
        self.error = reason
        self.get_logger().error(f"recording stopped: {reason}")
        self._stop_ros()
        try:
            self.writer.close()
        except BagError as err:
            self.get_logger().error(str(err))
        if not self.stopped.done():
            self.stopped.set_result(reason)

    def close(self) -> None:
        """Stop recording and close the bag (summary, indexes, metadata.yaml). Idempotent."""
        if self._closed:
            return
        # What DDS has received (and acknowledged) but nobody took yet is recorded too: take
        # every queue once more, then write everything in log-time order.
        try:
            self._drain_all()
        except Exception:  # noqa: BLE001 - the context may already be shut down
            pass
        self._write_batch()
        self._closed = True
        self.wake.set()
        try:
            self._stop_ros()
        except Exception:  # noqa: BLE001 - the context may already be shut down
            pass
        try:
            if self._receipts.held:  # no /clock came: keep them, at the node clock
                self._write_early(self.get_clock().now().nanoseconds)
            self.writer.close()
            self.get_logger().info(
                f"closed {self.writer.path}: {self.writer.message_count} messages on "
                f"{len(self.writer.topics)} topics"
            )
        except BagError as err:
            self.error = str(err)
            print(f"recorder: error: {err}", file=sys.stderr)

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        self.close()
        super().destroy_node()


def spin(executor, node: RecorderNode, should_stop: Callable[[], bool],
         timeout_s: float = 0.1, wake: threading.Event | None = None) -> None:
    """Spin ``executor`` (with ``node`` in it) until ``should_stop()`` or recording stops.

    After each pass that took messages it waits ``node.batch_period_s``, so the queues fill and
    the next pass takes a batch: one wake-up per batch instead of one per message (log times
    are those of the DDS receipt, so the wait costs no accuracy). The wait is on ``wake``
    (default ``node.wake``, set when recording ends), so a stop request that sets it ends the
    wait at once. The recorder process and the demo's recorder thread both spin this way.
    """
    wake = node.wake if wake is None else wake
    taken = node.writer.message_count
    while not should_stop() and not node.stopped.done():
        executor.spin_once(timeout_sec=timeout_s)
        if node.writer.message_count != taken:
            taken = node.writer.message_count
            if node.batch_period_s > 0.0:
                wake.wait(node.batch_period_s)


def _spin_batches(executor, node: RecorderNode, stop: threading.Event) -> None:
    """The runner's spin hook: :func:`spin`, its batch wait ended by the stop request."""
    spin(executor, node, stop.is_set, wake=stop)


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM/shutdown or a write error; return the exit status.

    0 after a clean stop, 1 if recording stopped on a write error, 2 if it could not start
    (bad parameter or unwritable output); errors are one line on stderr.
    """
    # SIGINT/SIGTERM only raise a flag (ros.runner): the callback being run finishes its
    # write, then the batch loop ends and destroying the node closes the bag.
    return run_node(
        RecorderNode,
        args,
        spin=_spin_batches,
        exit_status=lambda node: 1 if node.error else 0,
        executor="single",  # _drain_all takes from the subscription handles between waits
        start_errors=(BagError, ValueError, ParameterException, NameValidationException),
        error_prefix="recorder: error: ",
    )


if __name__ == "__main__":
    sys.exit(main())
