"""Read rosbag2/MCAP bags: complete, split, and unfinished (a recorder that crashed).

:class:`BagReader` scans the MCAP records of every file from the start, so it needs neither the
summary nor the footer: a file cut off by SIGKILL or a full disk is read up to its last complete
record (the partial record at the end is reported as dropped bytes). Chunk CRCs are checked.
Everything that is not a readable bag raises :class:`~omni_vehicle.bag.errors.BagError` with one
line naming the file and the cause.
"""

from __future__ import annotations

import re
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from omni_vehicle.bag import metadata as md
from omni_vehicle.bag.errors import BagError

MCAP_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")
# Footer record (opcode, length, summary start, summary offset start, summary CRC) + magic.
_FOOTER = struct.Struct("<BQQQI")
_FOOTER_AND_MAGIC = _FOOTER.size + len(MCAP_MAGIC)
_SPLIT_INDEX = re.compile(r"_(\d+)\.mcap$")


@dataclass(frozen=True)
class TopicInfo:
    """One recorded topic.

    Attributes
    ----------
    name : str
        Topic name as recorded.
    msgtype : str
        ``pkg/msg/Type`` (the schema name).
    count : int
        Messages readable on the topic.
    offered_qos_profiles : str
        The channel's ``offered_qos_profiles`` YAML (see :mod:`omni_vehicle.bag.qos`).
    type_description_hash : str
        The channel's ``topic_type_hash`` (``""`` if absent).
    schema_encoding : str
        ``ros2msg`` for bags written by rosbag2 or this package.
    definition : str
        The schema text.
    """

    name: str
    msgtype: str
    count: int
    offered_qos_profiles: str
    type_description_hash: str
    schema_encoding: str = "ros2msg"
    definition: str = ""


@dataclass(frozen=True)
class FileInfo:
    """One storage file of a bag.

    Attributes
    ----------
    path : Path
        The file.
    complete : bool
        True if the file ends with a footer (closed cleanly); False for a crashed recording.
    message_count : int
        Readable messages.
    start_time_ns, end_time_ns : int
        First and last log time (0 when empty).
    compression : tuple of str
        Chunk compressions found (``"zstd"``, ``"lz4"``, ``"none"``).
    dropped_bytes : int
        Bytes at the end that do not form a complete record (lost in a crash).
    library, profile : str
        From the MCAP header.
    """

    path: Path
    complete: bool
    message_count: int
    start_time_ns: int
    end_time_ns: int
    compression: tuple
    dropped_bytes: int
    library: str
    profile: str


@dataclass(frozen=True, slots=True)
class BagMessage:
    """One message: serialized CDR ``data`` as recorded, times in ns."""

    topic: str
    msgtype: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass
class _Scan:
    complete: bool = False
    dropped_bytes: int = 0
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    compression: set = field(default_factory=set)


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return text[0] if text else type(err).__name__


def _records(path: Path, scan: _Scan) -> Iterator[Any]:
    """Yield the records of one MCAP file (chunks opened), filling ``scan`` on the way."""
    try:
        stream = path.open("rb")
    except OSError as err:
        raise BagError(f"cannot open {path}: {err.strerror or err}") from None
    with stream:
        magic = stream.read(len(MCAP_MAGIC))
        if not magic:
            raise BagError(f"{path} is empty (0 bytes), not an MCAP file")
        if magic != MCAP_MAGIC:
            raise BagError(f"{path} is not an MCAP file (bad magic bytes)")
        size = path.stat().st_size
        first = True
        while True:
            offset = stream.tell()
            head = stream.read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                scan.dropped_bytes = size - offset
                return
            opcode, length = _RECORD_HEAD.unpack(head)
            if length > size - offset - _RECORD_HEAD.size:
                scan.dropped_bytes = size - offset
                return
            body = stream.read(length)
            if first and opcode != Opcode.HEADER:
                raise BagError(f"{path} is corrupt: the first record is not an MCAP header")
            first = False
            try:
                if opcode == Opcode.CHUNK:
                    chunk = Chunk.read(ReadDataStream(BytesIO(body)))
                    scan.compression.add(chunk.compression or "none")
                    records = breakup_chunk(chunk, validate_crc=True)
                    yield from records
                    continue
                record = _parse(opcode, body, length)
            except BagError:
                raise
            except Exception as err:  # noqa: BLE001 - any parse failure of untrusted bytes
                raise BagError(
                    f"{path} is corrupt at byte {offset}: {type(err).__name__}: {_first_line(err)}"
                ) from None
            if isinstance(record, Header):
                scan.header = record
            elif isinstance(record, Footer):
                tail = stream.read(len(MCAP_MAGIC))
                if tail != MCAP_MAGIC:
                    scan.dropped_bytes = size - stream.tell() + len(tail)
                    return
                scan.complete = True
                return
            if record is not None:
                yield record


def _parse(opcode: int, body: bytes, length: int) -> Any:
    data = ReadDataStream(BytesIO(body))
    if opcode == Opcode.HEADER:
        return Header.read(data)
    if opcode == Opcode.SCHEMA:
        return Schema.read(data)
    if opcode == Opcode.CHANNEL:
        return Channel.read(data)
    if opcode == Opcode.MESSAGE:
        return Message.read(data, length)
    if opcode == Opcode.METADATA:
        return Metadata.read(data)
    if opcode == Opcode.FOOTER:
        return Footer.read(data)
    return None  # indexes, statistics, data end: rebuilt, never trusted


def _split_index(path: Path) -> tuple[int, str]:
    match = _SPLIT_INDEX.search(path.name)
    return (int(match.group(1)) if match else -1, path.name)


def resolve_bag_files(path: str | Path) -> tuple[Path, list[Path], dict | None]:
    """``(bag_dir, storage files in order, metadata or None)`` for a bag directory or file.

    Files present in the directory but not (yet) listed in ``metadata.yaml`` (a crash after a
    split) are included after the listed ones.

    Raises
    ------
    BagError
        Missing path, no ``.mcap`` files, or a file listed in ``metadata.yaml`` that is missing.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag not found: {path}")
    if path.is_file():
        return path.parent, [path], None
    meta = None
    listed: list[Path] = []
    if (path / md.METADATA_FILENAME).exists():
        meta = md.read_metadata_yaml(path)
        listed = [path / Path(str(p)).name for p in meta["relative_file_paths"]]
        missing = [str(p) for p in listed if not p.exists()]
        if missing:
            raise BagError(f"bag {path}: files listed in metadata.yaml are missing: {missing}")
    extra = sorted((p for p in path.glob("*.mcap") if p not in listed), key=_split_index)
    files = listed + extra
    if not files:
        raise BagError(f"bag {path} contains no .mcap file")
    return path, files, meta


class BagReader:
    """Reader of a rosbag2/MCAP bag (directory or one ``.mcap`` file), finished or not.

    Parameters
    ----------
    path : str or Path
        A bag directory (with or without ``metadata.yaml``) or one ``.mcap`` file.

    Attributes
    ----------
    topics : dict of str to TopicInfo
        Every recorded topic with its readable message count.
    files : list of FileInfo
        The storage files in order.
    metadata : dict or None
        The ``metadata.yaml`` mapping, if the bag has one.

    Raises
    ------
    BagError
        Missing path, not MCAP, corrupt data (bad CRC, undecodable chunk), listed file missing.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.bag_dir, self._paths, self.metadata = resolve_bag_files(self.path)
        self.files: list[FileInfo] = []
        self._topics: dict[str, dict[str, Any]] = {}
        for file_path in self._paths:
            self.files.append(self._index(file_path))
        self.topics: dict[str, TopicInfo] = {
            name: TopicInfo(name=name, **fields) for name, fields in self._topics.items()
        }

    def _index(self, path: Path) -> FileInfo:
        return self._index_from_summary(path) or self._index_by_scan(path)

    def _index_from_summary(self, path: Path) -> FileInfo | None:
        """Counts, times and channels from a finished file's summary (None: scan instead).

        Used only when the footer's summary CRC matches, so a damaged summary is never trusted;
        the messages themselves are still checked (chunk CRCs) when they are read.
        """
        try:
            size = path.stat().st_size
            with path.open("rb") as stream:
                stream.seek(size - _FOOTER_AND_MAGIC)
                tail = stream.read(_FOOTER_AND_MAGIC)
                if len(tail) != _FOOTER_AND_MAGIC or tail[-8:] != MCAP_MAGIC:
                    return None
                opcode, length, summary_start, _, summary_crc = _FOOTER.unpack(tail[:-8])
                if opcode != Opcode.FOOTER or length != 20 or not summary_start or not summary_crc:
                    return None
                stream.seek(summary_start)
                # The CRC covers the summary up to the footer's own CRC field (MCAP spec).
                covered = stream.read(size - len(MCAP_MAGIC) - 4 - summary_start)
                if zlib.crc32(covered) != summary_crc:
                    return None
                stream.seek(0)
                reader = make_reader(stream)
                header = reader.get_header()
                summary = reader.get_summary()
        except Exception:  # noqa: BLE001 - any doubt about the summary: scan the records
            return None
        if summary is None or summary.statistics is None:
            return None
        stats = summary.statistics
        scan = _Scan(complete=True, header=header, schemas=dict(summary.schemas))
        for channel in summary.channels.values():
            self._add_channel(path, channel, scan)
        for channel_id, count in stats.channel_message_counts.items():
            channel = summary.channels.get(channel_id)
            if channel is None:
                return None
            self._topics[channel.topic]["count"] += count
        compression = tuple(sorted({c.compression or "none" for c in summary.chunk_indexes}))
        return FileInfo(
            path=path,
            complete=True,
            message_count=stats.message_count,
            start_time_ns=stats.message_start_time if stats.message_count else 0,
            end_time_ns=stats.message_end_time if stats.message_count else 0,
            compression=compression,
            dropped_bytes=0,
            library=header.library,
            profile=header.profile,
        )

    def _index_by_scan(self, path: Path) -> FileInfo:
        scan = _Scan()
        count = 0
        start = end = 0
        for record in _records(path, scan):
            if isinstance(record, Schema):
                scan.schemas[record.id] = record
            elif isinstance(record, Channel):
                scan.channels[record.id] = record
                self._add_channel(path, record, scan)
            elif isinstance(record, Message):
                channel = scan.channels.get(record.channel_id)
                if channel is None:
                    raise BagError(f"{path} is corrupt: message on unknown channel "
                                   f"{record.channel_id}")
                self._topics[channel.topic]["count"] += 1
                if count == 0:
                    start = end = record.log_time
                else:
                    start, end = min(start, record.log_time), max(end, record.log_time)
                count += 1
            elif isinstance(record, Metadata):
                scan.metadata.append(record)
        if scan.header is None:
            raise BagError(f"{path} is truncated before the end of its MCAP header")
        return FileInfo(
            path=path,
            complete=scan.complete,
            message_count=count,
            start_time_ns=start,
            end_time_ns=end,
            compression=tuple(sorted(scan.compression)),
            dropped_bytes=scan.dropped_bytes,
            library=scan.header.library,
            profile=scan.header.profile,
        )

    def _add_channel(self, path: Path, channel: Channel, scan: _Scan) -> None:
        schema = scan.schemas.get(channel.schema_id)
        if schema is None:
            raise BagError(f"{path} is corrupt: channel {channel.topic} has no schema")
        known = self._topics.get(channel.topic)
        if known is not None:
            if known["msgtype"] != schema.name:
                raise BagError(f"{path}: topic {channel.topic} changes type from "
                               f"{known['msgtype']} to {schema.name}")
            return
        self._topics[channel.topic] = {
            "msgtype": schema.name,
            "count": 0,
            "offered_qos_profiles": channel.metadata.get("offered_qos_profiles", ""),
            "type_description_hash": channel.metadata.get("topic_type_hash", ""),
            "schema_encoding": schema.encoding,
            "definition": schema.data.decode("utf-8", errors="replace"),
        }

    # ------------------------------------------------------------------ summary
    @property
    def message_count(self) -> int:
        """Readable messages in all files."""
        return sum(f.message_count for f in self.files)

    @property
    def start_time_ns(self) -> int:
        """First log time in ns (0 for an empty bag)."""
        times = [f.start_time_ns for f in self.files if f.message_count]
        return min(times) if times else 0

    @property
    def end_time_ns(self) -> int:
        """Last log time in ns (0 for an empty bag)."""
        times = [f.end_time_ns for f in self.files if f.message_count]
        return max(times) if times else 0

    @property
    def duration_ns(self) -> int:
        """Last minus first log time in ns."""
        return self.end_time_ns - self.start_time_ns

    @property
    def complete(self) -> bool:
        """True if every file was closed cleanly (summary and footer present)."""
        return all(f.complete for f in self.files)

    @property
    def compression(self) -> str:
        """Chunk compression(s) of the bag, e.g. ``"zstd"`` (``"none"`` if uncompressed)."""
        found = sorted({c for f in self.files for c in f.compression})
        return ", ".join(found) if found else "none"

    # ------------------------------------------------------------------ messages
    def messages(self, topics: list[str] | set[str] | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order (file after file, sorted within each file).

        Parameters
        ----------
        topics : iterable of str, optional
            Only these topics (all when None).

        Raises
        ------
        BagError
            If a file changed or became unreadable since the bag was opened.
        """
        wanted = None if topics is None else set(topics)
        for path in self._paths:
            scan = _Scan()
            batch: list[BagMessage] = []
            for record in _records(path, scan):
                if isinstance(record, Schema):
                    scan.schemas[record.id] = record
                elif isinstance(record, Channel):
                    scan.channels[record.id] = record
                elif isinstance(record, Message):
                    channel = scan.channels[record.channel_id]
                    if wanted is not None and channel.topic not in wanted:
                        continue
                    schema = scan.schemas[channel.schema_id]
                    batch.append(BagMessage(channel.topic, schema.name, record.data,
                                            record.log_time, record.publish_time))
            batch.sort(key=lambda m: m.log_time_ns)
            yield from batch

