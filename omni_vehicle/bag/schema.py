"""Message definitions as rosbag2 stores them: ``ros2msg`` schema text and type hashes.

rosbag2 (Jazzy, ``rosbag2_cpp`` ``LocalMessageDefinitionSource``) stores, for each topic type,
the ``.msg`` file of the type verbatim (comments kept), followed by every type it depends on,
depth first, each dependency once. Dependencies of one file are visited in sorted order; each
is preceded by a newline, a line of 80 ``=`` and a line ``MSG: <type as written in the field>``
(for example ``MSG: std_msgs/Header``). This module rebuilds exactly that text from the
installed ``share/<pkg>/msg/<Type>.msg`` files. It needs no ROS Python packages.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

from omni_vehicle.bag.errors import BagError

#: The two-line separator written before every dependency (80 ``=``).
SEPARATOR = "=" * 80 + "\n"

# Field types in a .msg file: the first word of a line, optionally followed by an array suffix,
# then white space ("geometry_msgs/Pose[] poses"). Comment lines start with "#" and never match.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TYPE_NAME = re.compile(r"^([a-zA-Z0-9_]+)/(?:msg/)?([a-zA-Z0-9_]+)$")
_PRIMITIVES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string",
    }
)
_MAX_DEPTH = 50


def split_type_name(msgtype: str) -> tuple[str, str]:
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into ``(pkg, Type)``.

    Raises
    ------
    BagError
        If ``msgtype`` is not a message type name.
    """
    match = _TYPE_NAME.match(msgtype)
    if match is None:
        raise BagError(f"not a message type name: {msgtype!r} (expected 'pkg/msg/Type')")
    return match.group(1), match.group(2)


def canonical_type_name(msgtype: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    pkg, name = split_type_name(msgtype)
    return f"{pkg}/msg/{name}"


def share_directories() -> list[Path]:
    """Where interface files are looked up: ``$AMENT_PREFIX_PATH/*/share``, then ``sys.prefix``."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    dirs: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / "share"
        if share.is_dir() and share not in dirs:
            dirs.append(share)
    return dirs


def find_interface_file(msgtype: str, suffix: str = ".msg") -> Path | None:
    """The installed ``share/<pkg>/msg/<Type><suffix>`` file of ``msgtype``, or None."""
    pkg, name = split_type_name(msgtype)
    for share in share_directories():
        candidate = share / pkg / "msg" / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    return None


def msg_dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of one ``.msg`` text, sorted, as rosbag2 parses them.

    Types without a package (``Header`` inside ``std_msgs``) get ``package`` prepended.
    """
    deps: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


@lru_cache(maxsize=256)
def _read_msg(msgtype: str) -> str:
    path = find_interface_file(msgtype)
    if path is None:
        raise BagError(
            f"no .msg definition installed for {msgtype} "
            f"(looked in {', '.join(str(d) for d in share_directories())})"
        )
    return path.read_text(encoding="utf-8")


@lru_cache(maxsize=256)
def schema_text(msgtype: str) -> str:
    """The complete ``ros2msg`` definition of ``msgtype``, concatenated as rosbag2 does.

    Parameters
    ----------
    msgtype : str
        ``pkg/msg/Type`` (``pkg/Type`` is accepted too).

    Returns
    -------
    str
        The type's ``.msg`` text followed by each dependency, depth first, once each.

    Raises
    ------
    BagError
        If the type or one of its dependencies has no installed ``.msg`` file.
    """
    seen: set[str] = set()

    def expand(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"message definition of {msgtype} nests too deeply")
        text = _read_msg(type_name)
        package, _ = split_type_name(type_name)
        out = text
        for dep in msg_dependencies(text, package):
            if dep in seen:
                continue
            seen.add(dep)
            out += "\n" + SEPARATOR + f"MSG: {dep}\n" + expand(dep, depth - 1)
        return out

    split_type_name(msgtype)
    return expand(msgtype, _MAX_DEPTH)


@lru_cache(maxsize=256)
def type_description_hash(msgtype: str) -> str:
    """The ``RIHS01_...`` type hash of ``msgtype`` from its installed ``.json``, or ``""``.

    rosidl generates ``share/<pkg>/msg/<Type>.json`` with the REP 2011 type description and its
    hash; rosbag2 stores the same string as ``type_description_hash``.
    """
    path = find_interface_file(msgtype, ".json")
    if path is None:
        return ""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        wanted = canonical_type_name(msgtype)
        for entry in doc.get("type_hashes", []):
            if entry.get("type_name") == wanted:
                return str(entry.get("hash_string", ""))
    except (OSError, ValueError, AttributeError):
        return ""
    return ""
