"""The one exception of the bag package: :class:`BagError`, a clear one-line message."""

from __future__ import annotations


class BagError(Exception):
    """A bag cannot be read, written or recovered; ``str(err)`` is one line saying why.

    Raised for missing, truncated, corrupt or non-MCAP inputs and for output paths that cannot
    be written (unwritable directory, disk full). The message names the path and the cause.
    """
