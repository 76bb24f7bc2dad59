"""A small YAML emitter laid out like yaml-cpp, the emitter rosbag2 uses.

rosbag2 writes ``metadata.yaml``, the ``serialized_metadata`` of the MCAP metadata record and the
``offered_qos_profiles`` channel metadata with yaml-cpp: block style, two-space indent, sequence
items indented under their key, ``~`` for null, ``[]`` for an empty sequence, no trailing newline.
Reproducing that layout keeps our files byte-comparable with the ones ``ros2 bag record`` writes;
any YAML reader reads them either way.
"""

from __future__ import annotations

import json
import re

_PLAIN = re.compile(r"[A-Za-z_/][A-Za-z0-9_./:\-]*\Z")
_RESERVED = frozenset({"true", "false", "yes", "no", "on", "off", "null", "y", "n", "~"})


def scalar(value: object) -> str:
    """One YAML scalar: ``true``/``false``, integers, ``~``, plain or double-quoted strings."""
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if _PLAIN.match(text) and text.lower() not in _RESERVED:
        return text
    return json.dumps(text)


def _lines(value: object, indent: int) -> list[str]:
    pad = " " * indent
    out: list[str] = []
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict) and item:
                out.append(f"{pad}{key}:")
                out += _lines(item, indent + 2)
            elif isinstance(item, list) and item:
                out.append(f"{pad}{key}:")
                out += _lines(item, indent + 2)
            elif isinstance(item, list):
                out += [f"{pad}{key}:", f"{pad}  []"]
            elif isinstance(item, dict):
                out.append(f"{pad}{key}: {{}}")
            else:
                out.append(f"{pad}{key}: {scalar(item)}")
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, (dict, list)) and item:
                sub = _lines(item, indent + 2)
                sub[0] = pad + "- " + sub[0][indent + 2:]
                out += sub
            else:
                out.append(f"{pad}- {scalar(item) if not isinstance(item, (dict, list)) else '[]'}")
    else:
        out.append(pad + scalar(value))
    return out


def dump(value: object) -> str:
    """``value`` (dicts, lists, scalars) as yaml-cpp block YAML, without a trailing newline."""
    if isinstance(value, list) and not value:
        return "[]"
    return "\n".join(_lines(value, 0))
