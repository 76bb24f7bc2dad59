"""Protobuf wire format of the Foxglove messages the bridge draws, written by hand.

The bridge sends ``/tf`` (``foxglove.FrameTransforms``) at 30 Hz and ``/scene``
(``foxglove.SceneUpdate``) at 10 Hz. Building them as the SDK's message objects costs one Python
object per vector, quaternion, colour and path point (a path has thousands), then the SDK
encodes them again; these functions write the same bytes directly. They follow the encoder the
SDK uses (prost, proto3): fields in field-number order, a scalar equal to its default (0.0,
-0.0, 0, '', false) left out, a sub-message that is set always written (even when empty), and
lengths as varints. The tests compare them with the SDK's own ``encode()`` byte for byte,
including the zeros that are left out. A message whose structure repeats is then filled into a
:class:`DoublesTemplate` (one numpy copy of its doubles) rather than written field by field.

Field numbers are those of the ``foxglove`` schemas (``foxglove/schemas`` on GitHub):
``Vector3``/``Point3`` x, y, z = 1, 2, 3; ``Quaternion`` x, y, z, w = 1..4; ``Color`` r, g, b, a =
1..4; ``Pose`` position 1, orientation 2; ``FrameTransform`` parent_frame_id 2, child_frame_id 3,
translation 4, rotation 5; ``FrameTransforms`` transforms 1; ``ArrowPrimitive`` pose 1,
shaft_length 2, shaft_diameter 3, head_length 4, head_diameter 5, color 6;
``CylinderPrimitive`` pose 1, size 2, bottom_scale 3, top_scale 4, color 5; ``LinePrimitive``
type 1, thickness 3, points 5, color 6; ``SceneEntity`` frame_id 2, id 3, arrows 7,
cylinders 10, lines 11; ``SceneUpdate`` entities 2.

Private (see the package docstring): the bridge's only client is :mod:`.messages`.
"""

from __future__ import annotations

import struct

import numpy as np

_DOUBLE = struct.Struct("<d")
#: Keys of double fields 1..8 (wire type 1, 64-bit).
_DOUBLE_KEYS = tuple(bytes([(f << 3) | 1]) for f in range(0, 9))


def varint(n: int) -> bytes:
    """The base-128 varint of ``n`` >= 0."""
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def key(field: int, wire_type: int) -> bytes:
    """The key of field ``field`` with wire type ``wire_type`` (2: length-delimited)."""
    return varint((field << 3) | wire_type)


#: Keys of length-delimited fields 1..15, and the varints of lengths 0..127 (one byte each).
_SUB_KEYS = tuple(bytes([(f << 3) | 2]) for f in range(0, 16))
_SHORT = tuple(bytes([n]) for n in range(128))


def sub(field: int, payload: bytes) -> bytes:
    """A length-delimited field (``field`` < 16): a sub-message (written even when empty) or a
    string."""
    n = len(payload)
    return _SUB_KEYS[field] + (_SHORT[n] if n < 128 else varint(n)) + payload


def string(field: int, text: str) -> bytes:
    """A string field (left out when empty)."""
    return sub(field, text.encode()) if text else b""


def doubles(values, first: int = 1) -> bytes:
    """Double fields ``first``, ``first + 1``, ... of ``values``, zeros left out."""
    pack, keys = _DOUBLE.pack, _DOUBLE_KEYS
    return b"".join([keys[f] + pack(v) for f, v in enumerate(values, first) if v != 0.0])


_CONSTANT: dict[tuple, bytes] = {}


def constant_doubles(values: tuple, first: int = 1) -> bytes:
    """:func:`doubles` of a tuple that recurs (a colour, a size), remembered."""
    k = (first, *values)
    out = _CONSTANT.get(k)
    if out is None:
        out = _CONSTANT[k] = doubles(values, first)
    return out


def double(field: int, value: float) -> bytes:
    """One double field (left out when zero)."""
    return _DOUBLE_KEYS[field] + _DOUBLE.pack(value) if value != 0.0 else b""


def pose(position, orientation) -> bytes:
    """A ``foxglove.Pose`` of position (x, y, z) and quaternion (x, y, z, w)."""
    return sub(1, doubles(position)) + sub(2, doubles(orientation))


# A Point3 as a repeated field of its parent, the common case of three non-zero coordinates:
# key, length 27, then x, y, z each after its key (29 bytes).
_POINT = struct.Struct("<BdBdBd")  # x, y, z with their keys (27 bytes)
_POINT_SIZE = 29


_POINT_ROWS: dict[int, np.ndarray] = {}


def _point_template(field: int) -> np.ndarray:
    row = _POINT_ROWS.get(field)
    if row is None:
        row = _POINT_ROWS[field] = np.zeros(_POINT_SIZE, dtype=np.uint8)
        row[[0, 1, 2, 11, 20]] = ((field << 3) | 2, 27, 0x09, 0x11, 0x19)
    return row


#: Strips of at most this many points are written point by point.
FEW_POINTS = 16


def points(field: int, xyz: np.ndarray) -> bytes:
    """Repeated ``foxglove.Point3`` field ``field`` (< 16) of the rows of ``xyz`` (K, 3).

    Vectorised for long strips: the rows without a zero coordinate are written by numpy in one
    go, the others (a path starting at the origin) one by one.
    """
    xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
    if len(xyz) <= FEW_POINTS:  # numpy's fixed cost is more than a few points one by one
        head, pack = _SUB_KEYS[field] + b"\x1b", _POINT.pack
        return b"".join([head + pack(0x09, x, 0x11, y, 0x19, z) if x and y and z
                         else sub(field, doubles((x, y, z))) for x, y, z in xyz.tolist()])
    rec = np.empty((len(xyz), _POINT_SIZE), dtype=np.uint8)
    rec[:] = _point_template(field)
    raw = np.ascontiguousarray(xyz, dtype="<f8").view(np.uint8)  # (K, 24): x, y, z
    rec[:, 3:11], rec[:, 12:20], rec[:, 21:29] = raw[:, 0:8], raw[:, 8:16], raw[:, 16:24]
    odd = np.flatnonzero(np.any(xyz == 0.0, axis=1))
    if odd.size == 0:
        return rec.tobytes()
    data = memoryview(rec.tobytes())
    size = _POINT_SIZE
    parts, start = [], 0
    for i in odd.tolist():
        parts.append(data[start * size:i * size])
        parts.append(sub(field, doubles(xyz[i].tolist())))
        start = i + 1
    parts.append(data[start * size:])
    return b"".join(parts)


def _sentinels(count: int) -> np.ndarray:
    """``count`` distinct non-zero doubles no real message holds."""
    return -(np.arange(count, dtype=np.float64) + 1.0) * 1.2345678e-300


class DoublesTemplate:
    """Bytes of one message shape whose doubles change, re-filled per message.

    A message of fixed structure (frame names, entity ids, point counts) differs from one
    instant to the next only in its doubles, and since each double that is written takes nine
    bytes, the layout depends only on which of them are zero (left out). Per zero pattern the
    template is ``encode``'s own output for sentinel values, each found exactly once (never
    computed from the layout rules); then a message is one numpy copy of the doubles into it.

    Parameters
    ----------
    encode : callable
        ``encode(values) -> bytes``: the message of the sequence of ``count`` doubles ``values``.
    count : int
        Number of doubles.
    max_shapes : int
        Zero patterns remembered (beyond, the oldest are forgotten).
    """

    def __init__(self, encode, count: int, max_shapes: int = 64):
        self._encode = encode
        self.count = int(count)
        self._max_shapes = int(max_shapes)
        self._shapes: dict[bytes, tuple[np.ndarray, np.ndarray] | None] = {}

    def _build(self, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        values = np.zeros(self.count)
        values[mask] = _sentinels(int(mask.sum()))
        data = self._encode(values.tolist())
        offsets = []
        for needle in values[mask].tolist():
            raw = _DOUBLE.pack(needle)
            at = data.find(raw)
            if at < 0 or data.find(raw, at + 1) >= 0:
                return None  # not exactly once: encode this shape every time
            offsets.append(at)
        index = (np.array(offsets, dtype=np.intp).reshape(-1, 1) + np.arange(8)).ravel()
        return np.frombuffer(data, dtype=np.uint8).copy(), index

    def encode(self, values) -> bytes:
        """The message of ``values`` (``count`` doubles): ``encode(values)``, byte for byte."""
        values = np.asarray(values, dtype="<f8").reshape(self.count)
        mask = values != 0.0
        key = mask.tobytes()
        if key not in self._shapes:
            if len(self._shapes) >= self._max_shapes:
                del self._shapes[next(iter(self._shapes))]
            self._shapes[key] = self._build(mask)
        shape = self._shapes[key]
        if shape is None:
            return self._encode(values.tolist())
        buf, index = shape
        out = buf.copy()
        out[index] = values[mask].view(np.uint8)
        return out.tobytes()
