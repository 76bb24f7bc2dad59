"""Taking what has queued on a subscription without going back to the executor."""

from __future__ import annotations

from collections.abc import Iterator


def take_queued(subscription, limit: int | None = None, raw: bool = True) -> Iterator[tuple]:
    """Yield ``(message, info)`` taken from ``subscription``'s queue until it is empty.

    ``message`` is the serialized bytes (``raw``, as the recorder takes them) or the message,
    ``info`` the message info dict (``received_timestamp``, ``source_timestamp``). At most
    ``limit`` messages when given. Uses rclpy's subscription handle: callers catch the error
    an rclpy whose internals changed raises, and fall back to the executor's delivery.

    The classic executor takes one message per wait and rebuilds its wait set in Python each
    time (about 0.15 ms); taking here costs a fraction of that.
    """
    handle = subscription.handle
    count = 0
    while limit is None or count < limit:
        with handle:
            taken = handle.take_message(subscription.msg_type, raw)
        if taken is None:
            return
        count += 1
        yield taken[0], taken[1]
