"""The joint positions of a serialized ``sensor_msgs/msg/JointState``, straight from CDR bytes.

Private (not public API). The bridge draws ``/tf`` at ``tf_rate_hz`` from the latest
``joint_states`` bytes; deserializing them into a Python ``JointState`` (rclpy builds the
message, its header and four sequences through Python setters) costs about a millisecond on a
slow host, reading the names and the position array here costs a few microseconds.

Layout (XCDR1 little endian, ``00 01 00 00`` encapsulation; offsets aligned from the start of
the body, after those 4 bytes): ``header.stamp`` (int32 sec, uint32 nanosec), ``header.frame_id``
(uint32 length with the NUL, chars), ``name`` (uint32 count, then per name a string as above,
each length aligned to 4), ``position`` (uint32 count, doubles aligned to 8), then ``velocity``
and ``effort`` (not read).
"""

from __future__ import annotations

import struct

import numpy as np

_CDR_LE = b"\x00\x01"
_UINT32 = struct.Struct("<I")


class CdrError(ValueError):
    """The bytes are not a little-endian CDR JointState (or are truncated)."""


def _string_end(body: memoryview, pos: int) -> tuple[int, int]:
    """(start, end) of the chars of the string at ``pos`` (without the NUL)."""
    pos += -pos % 4
    (length,) = _UINT32.unpack_from(body, pos)
    start = pos + 4
    if length == 0 or start + length > len(body):
        raise CdrError(f"string of length {length} at offset {pos} does not fit")
    return start, start + length - 1


def joint_positions_from_cdr(data: bytes) -> tuple[tuple[str, ...], np.ndarray]:
    """The names and the positions of a serialized JointState.

    Parameters
    ----------
    data : bytes
        A serialized ``sensor_msgs/msg/JointState`` (little-endian CDR, as rmw_fastrtps and
        cyclonedds write it).

    Returns
    -------
    names : tuple of str
        The joint names.
    position : ndarray, shape (len(names),)
        ``position[]``, rad (a copy, float64).

    Raises
    ------
    CdrError
        Another encapsulation, truncated bytes, or ``position[]`` not as long as ``name[]``.
    """
    if bytes(data[:2]) != _CDR_LE:
        raise CdrError(f"not little-endian CDR (encapsulation {bytes(data[:4]).hex()})")
    body = memoryview(data)[4:]
    try:
        _, pos = _string_end(body, 8)  # header.frame_id after the stamp
        pos += 1  # the NUL
        pos += -pos % 4
        (count,) = _UINT32.unpack_from(body, pos)
        pos += 4
        names = []
        for _ in range(count):
            start, end = _string_end(body, pos)
            names.append(bytes(body[start:end]).decode("utf-8"))
            pos = end + 1
        pos += -pos % 4
        (n_pos,) = _UINT32.unpack_from(body, pos)
        pos += 4
        pos += -pos % 8
        if n_pos != count:
            raise CdrError(f"position[] has {n_pos} entries but name[] has {count}")
        if pos + 8 * n_pos > len(body):
            raise CdrError(f"position[] of {n_pos} doubles does not fit in {len(body)} bytes")
        position = np.frombuffer(body, dtype="<f8", count=n_pos, offset=pos).astype(np.float64)
    except (struct.error, UnicodeDecodeError) as exc:
        raise CdrError(f"not a JointState: {exc}") from None
    return tuple(names), position
