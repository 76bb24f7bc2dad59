"""``main(args)`` of a node: create it, spin, and shut down cleanly on Ctrl-C.

Jazzy has no ``with rclpy.init()``; this is the house pattern in one place: a configuration
error (bad parameter) is reported in one line and exits with status 2; SIGINT / external
shutdown exits with 0 after destroying the node.

Executor: rclpy's ``SingleThreadedExecutor`` rebuilds its wait set in Python for every wake-up
(several hundred microseconds with a node's parameter services), which alone would cost the
plant ~15 % of a core at 100 Hz. When rclpy ships the (C++) ``rclpy.experimental.EventsExecutor``
(Jazzy's rclpy 7.1 does) a node process uses it; ``OMNI_VEHICLE_EXECUTOR=single`` selects the
classic executor. Nodes do not depend on the choice (no guard conditions, no executor API).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable

from omni_vehicle.ros.params import ConfigError

#: Environment variable choosing the executor of a node process: ``events`` or ``single``.
EXECUTOR_ENV = "OMNI_VEHICLE_EXECUTOR"


def make_executor(context=None, kind: str | None = None):
    """An executor on ``context``: ``events`` (EventsExecutor, if available) or ``single``.

    Parameters
    ----------
    context : rclpy.context.Context, optional
    kind : str, optional
        Default: the ``OMNI_VEHICLE_EXECUTOR`` environment variable, else ``events``.
    """
    from rclpy.executors import SingleThreadedExecutor

    kind = kind or os.environ.get(EXECUTOR_ENV, "events")
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    elif kind != "single":
        raise ValueError(f"{EXECUTOR_ENV} must be 'events' or 'single', got {kind!r}")
    return SingleThreadedExecutor(context=context)


def run_node(factory: Callable[[], object], args: list[str] | None = None) -> int:
    """Run the node(s) built by ``factory()`` until SIGINT/SIGTERM; return the exit status.

    rclpy's own signal handler shuts the context down under a running callback (a busy plant
    is always in one), which then fails on its next publish and is logged as FATAL. Here the
    signal only sets a flag; the spin loop sees it within 0.1 s, after the current callback,
    and the node is destroyed and the context shut down from the main loop: exit status 0.

    Parameters
    ----------
    factory : callable
        Builds the node (after ``rclpy.init``), e.g. the Node subclass itself, or a list of
        nodes to spin together in one executor (``omni_vehicle.nodes.vehicle``).
    args : list of str, optional
        Full argv, program name first; ROS arguments after ``--ros-args``.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future

    stop = threading.Event()
    stopped = Future()  # completes on the signal: the executor returns even if always busy

    def on_signal(signum, frame):  # runs in the main thread, between two bytecodes
        stop.set()
        if not stopped.done():
            stopped.set_result(signum)

    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, on_signal)
        options = SignalHandlerOptions.NO
    except ValueError:  # not the main thread: leave the signals to rclpy
        options = SignalHandlerOptions.ALL
    try:
        rclpy.init(args=args, signal_handler_options=options)
        try:
            built = factory()
        except ConfigError as exc:
            print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
            return 2
        nodes = list(built) if isinstance(built, (list, tuple)) else [built]
        node = nodes[0]
        try:
            executor = make_executor(context=node.context)
        except ValueError as exc:
            print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
            for n in nodes:
                n.destroy_node()
            return 2
        try:
            for n in nodes:
                executor.add_node(n)
            # Spin until the signal's future rather than spin(): rclpy 7.1.6's
            # EventsExecutor.spin() does not run timers. This stays in the executor (C++ for
            # the EventsExecutor) however many callbacks it runs, where a spin_once per
            # callback would cost a round trip through Python each time; the signal handler
            # runs in the next Python callback and completes the future (the 0.1 s timeout
            # covers an idle executor).
            while not stop.is_set() and rclpy.ok(context=node.context):
                executor.spin_until_future_complete(stopped, timeout_sec=0.1)
        except (ExternalShutdownException, KeyboardInterrupt):
            pass
        finally:
            for n in nodes:
                executor.remove_node(n)
                n.destroy_node()
            executor.shutdown()
        return 0
    finally:
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
