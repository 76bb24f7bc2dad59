"""Summaries and recovery of bags: :func:`bag_info` and :func:`recover_bag`.

A recorder killed with SIGKILL (or stopped by a full disk) leaves MCAP files without summary,
indexes and footer, and no ``metadata.yaml``. :func:`recover_bag` rewrites each unfinished file
from its complete records (schemas, channels, messages and metadata are copied byte for byte,
the partial record at the end is dropped), adds indexes, summary and footer, and writes
``metadata.yaml``; then rosbag2, rosbags and Foxglove read the bag. Complete files are left
untouched.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import Writer

from omni_vehicle.bag import metadata as md
from omni_vehicle.bag.errors import BagError
from omni_vehicle.bag.qos import parse_qos_profiles
from omni_vehicle.bag.reader import (
    _SPLIT_INDEX,
    BagReader,
    FileInfo,
    _records,
    _Scan,
    resolve_bag_files,
)
from omni_vehicle.bag.writer import COMPRESSIONS, LIBRARY


def reader_metadata(reader: BagReader) -> dict[str, Any]:
    """The rosbag2 metadata mapping (version 9) describing what ``reader`` can read."""
    topics = [
        md.TopicEntry(
            name=t.name,
            msgtype=t.msgtype,
            offered_qos_profiles=tuple(parse_qos_profiles(t.offered_qos_profiles)),
            type_description_hash=t.type_description_hash,
            message_count=t.count,
        )
        for t in reader.topics.values()
    ]
    files = [
        md.FileEntry(f.path.name, f.start_time_ns, f.end_time_ns - f.start_time_ns,
                     f.message_count)
        for f in reader.files
    ]
    return md.bag_metadata(topics, files)


def bag_info(path: str | Path) -> dict[str, Any]:
    """Topics, types, counts, duration and compression of a bag.

    Parameters
    ----------
    path : str or Path
        Bag directory or ``.mcap`` file (unfinished files are read too).

    Returns
    -------
    dict
        ``path``, ``complete``, ``storage_identifier``, ``compression``, ``message_count``,
        ``start_time_ns``, ``end_time_ns``, ``duration_s``, ``files`` (list of dicts: ``path``,
        ``complete``, ``message_count``, ``dropped_bytes``, ``compression``, ``library``) and
        ``topics`` (list of dicts: ``name``, ``type``, ``count``, ``serialization_format``,
        ``offered_qos_profiles``, ``type_description_hash``).

    Raises
    ------
    BagError
        If the bag cannot be read.
    """
    reader = BagReader(path)
    return {
        "path": str(reader.path),
        "complete": reader.complete,
        "storage_identifier": "mcap",
        "compression": reader.compression,
        "message_count": reader.message_count,
        "start_time_ns": reader.start_time_ns,
        "end_time_ns": reader.end_time_ns,
        "duration_s": reader.duration_ns * 1e-9,
        "files": [
            {
                "path": str(f.path),
                "complete": f.complete,
                "message_count": f.message_count,
                "dropped_bytes": f.dropped_bytes,
                "compression": ", ".join(f.compression) or "none",
                "library": f.library,
            }
            for f in reader.files
        ],
        "topics": [
            {
                "name": t.name,
                "type": t.msgtype,
                "count": t.count,
                "serialization_format": "cdr",
                "offered_qos_profiles": t.offered_qos_profiles,
                "type_description_hash": t.type_description_hash,
            }
            for t in sorted(reader.topics.values(), key=lambda t: t.name)
        ],
    }


def _stamp(time_ns: int) -> str:
    return f"{time_ns // 10**9}.{time_ns % 10**9:09d}"


def format_bag_info(info: dict[str, Any]) -> str:
    """Human-readable text of a :func:`bag_info` dict (like ``ros2 bag info``)."""
    lines = [
        f"Bag:          {info['path']}",
        f"Status:       {'complete' if info['complete'] else 'UNFINISHED (run bag recover)'}",
        "Storage id:   mcap",
        f"Compression:  {info['compression']} (chunk)",
        f"Files:        {len(info['files'])}",
        f"Duration:     {info['duration_s']:.3f} s",
        f"Start:        {_stamp(info['start_time_ns'])} s",
        f"End:          {_stamp(info['end_time_ns'])} s",
        f"Messages:     {info['message_count']}",
        "Topics:",
    ]
    width = max([len(t["name"]) for t in info["topics"]] + [5])
    for t in info["topics"]:
        lines.append(f"  {t['name']:<{width}}  {t['type']:<40}  {t['count']:>9} msgs")
    for f in info["files"]:
        if f["dropped_bytes"]:
            lines.append(f"  note: {Path(f['path']).name}: {f['dropped_bytes']} trailing bytes "
                         "are an incomplete record (lost in a crash)")
    return "\n".join(lines)


def _rewrite(path: Path, info: FileInfo) -> int:
    """Rewrite one unfinished file completely; return the messages copied."""
    compression = info.compression[0] if info.compression else "zstd"
    tmp = path.with_name(path.name + ".recovering")
    copied = 0
    try:
        with tmp.open("wb") as stream:
            writer = Writer(stream, compression=COMPRESSIONS.get(compression,
                                                                 COMPRESSIONS["zstd"]))
            writer.start(profile=info.profile or "ros2", library=f"{LIBRARY}, recovered")
            scan = _Scan()
            schema_ids: dict[int, int] = {}
            channel_ids: dict[int, int] = {}
            last_metadata: Metadata | None = None
            for record in _records(path, scan):
                if isinstance(record, Schema) and record.id not in schema_ids:
                    schema_ids[record.id] = writer.register_schema(
                        record.name, record.encoding, record.data)
                elif isinstance(record, Channel) and record.id not in channel_ids:
                    channel_ids[record.id] = writer.register_channel(
                        record.topic, record.message_encoding,
                        schema_ids.get(record.schema_id, 0), dict(record.metadata))
                elif isinstance(record, Message):
                    writer.add_message(channel_ids[record.channel_id], record.log_time,
                                       record.data, record.publish_time, record.sequence)
                    copied += 1
                elif isinstance(record, Metadata):
                    if record.name == "rosbag2":
                        last_metadata = record
                    else:
                        writer.add_metadata(record.name, dict(record.metadata))
            if last_metadata is not None:
                writer.add_metadata(last_metadata.name, dict(last_metadata.metadata))
            writer.finish()
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise BagError(f"cannot rewrite {path}: {err.strerror or err}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return copied


def recover_bag(path: str | Path) -> dict[str, Any]:
    """Make an unfinished bag whole: summary and indexes for each file, then ``metadata.yaml``.

    Parameters
    ----------
    path : str or Path
        Bag directory, or one ``.mcap`` file (then ``metadata.yaml`` is rewritten only if the
        file lies in a bag directory named like it, ``<dir>/<dir>_<n>.mcap``).

    Returns
    -------
    dict
        ``path``, ``message_count`` (readable after recovery), ``metadata_yaml`` (path or None)
        and ``files``: one dict per file with ``path``, ``was_complete``, ``message_count``
        and ``dropped_bytes``.

    Raises
    ------
    BagError
        If the bag cannot be read or rewritten.
    """
    path = Path(path)
    if path.is_dir() and (path / md.METADATA_FILENAME).exists():
        try:
            resolve_bag_files(path)
        except BagError:
            # A broken metadata.yaml is rebuilt from the files (the old one is kept aside).
            os.replace(path / md.METADATA_FILENAME, path / (md.METADATA_FILENAME + ".broken"))
    bag_dir, _, _ = resolve_bag_files(path)
    before = BagReader(path)
    results = []
    for info in before.files:
        copied = info.message_count if info.complete else _rewrite(info.path, info)
        results.append({
            "path": str(info.path),
            "was_complete": info.complete,
            "message_count": copied,
            "dropped_bytes": info.dropped_bytes,
        })
    metadata_path = None
    in_bag_dir = path.is_dir() or (
        _SPLIT_INDEX.search(path.name) is not None
        and path.name.startswith(f"{path.parent.name}_")
    )
    if in_bag_dir:
        meta_file = bag_dir / md.METADATA_FILENAME
        if not path.is_dir() and meta_file.exists():
            meta_file.unlink()  # rebuilt below from every file of the bag directory
        metadata_path = str(md.write_metadata_yaml(bag_dir, reader_metadata(BagReader(bag_dir))))
    return {
        "path": str(path),
        "message_count": sum(r["message_count"] for r in results),
        "metadata_yaml": metadata_path,
        "files": results,
    }
