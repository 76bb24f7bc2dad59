"""Write a rosbag2 bag directory with MCAP storage, as ``ros2 bag record -s mcap`` does (Jazzy).

Layout: ``<output_dir>/metadata.yaml`` and ``<output_dir>/<name>_0.mcap`` (``_1``, ``_2``... after
splits), ``<name>`` being the directory's base name. Each MCAP file has profile ``ros2``, one
``ros2msg`` schema per type (:func:`omni_vehicle.bag.schema.schema_text`), one ``cdr`` channel per
topic with ``offered_qos_profiles`` and ``topic_type_hash`` metadata, a ``rosbag2`` metadata record
at the start and at the end of the file, chunk compression (zstd, lz4 or none), chunk and message
indexes and a summary.

Crash safety: messages are buffered in the open chunk; :meth:`BagWriter.flush` closes the chunk
and hands the bytes to the operating system. It runs on every :meth:`BagWriter.write` once
``flush_period_s`` has passed since the last flush (the recorder also calls it from a timer), so
a process killed with SIGKILL loses at most the messages of the last flush period; the rest is
read by :class:`omni_vehicle.bag.reader.BagReader` and made whole by
:func:`omni_vehicle.bag.recover.recover_bag`.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from omni_vehicle import __version__
from omni_vehicle.bag import metadata as md
from omni_vehicle.bag.errors import BagError
from omni_vehicle.bag.qos import dump_qos_profiles, parse_qos_profiles
from omni_vehicle.bag.schema import canonical_type_name, schema_text, type_description_hash

#: The MCAP header ``library`` string of files written here.
LIBRARY = f"omni_vehicle.bag {__version__} (python mcap)"
#: MCAP C++'s default chunk size, which rosbag2 keeps: 768 KiB of uncompressed records.
DEFAULT_CHUNK_SIZE = 768 * 1024
DEFAULT_FLUSH_PERIOD_S = 0.5
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}
# Bytes of a Message record besides its payload (opcode, length, channel, sequence, 2 times).
_MESSAGE_OVERHEAD = 31


def _open_output(path: Path) -> IO[bytes]:
    """Open a new storage file for writing (refuses to overwrite); tests replace this."""
    return open(path, "xb")  # noqa: SIM115 - owned and closed by BagWriter


def _os_reason(err: BaseException) -> str:
    if isinstance(err, OSError) and err.strerror:
        return err.strerror
    return str(err) or type(err).__name__


@dataclass
class _Topic:
    name: str
    msgtype: str
    qos_profiles: tuple
    qos_yaml: str
    type_hash: str
    definition: str
    encoding: str
    count: int = 0


@dataclass
class _File:
    path: Path
    stream: IO[bytes]
    mcap: Writer
    channel_ids: dict[str, int] = field(default_factory=dict)
    schema_ids: dict[str, int] = field(default_factory=dict)
    count: int = 0
    start_ns: int = 0
    end_ns: int = 0

    def entry(self) -> md.FileEntry:
        return md.FileEntry(self.path.name, self.start_ns, self.end_ns - self.start_ns, self.count)


class BagWriter:
    """Writer of one rosbag2/MCAP bag directory.

    Parameters
    ----------
    output_dir : str or Path
        The bag directory; it must not exist or be empty. Created with its parents.
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size : int
        Bytes of uncompressed records after which a chunk is closed, > 0.
    flush_period_s : float
        Longest time in s a written message stays in memory before it reaches the file, > 0.
    max_bagfile_size : int
        Start a new ``_<n>.mcap`` file once the current one reaches this many bytes (0: never).
    max_bagfile_duration_s : float
        Start a new file once the current one spans this many seconds of log time (0: never).
    fsync : bool
        Also ``fsync`` on every flush (survives power loss, not only a process crash; slower).

    Raises
    ------
    ValueError
        For an invalid argument (named in the message).
    BagError
        If the directory cannot be created or already holds files.
    """

    def __init__(
        self,
        output_dir: str | os.PathLike,
        compression: str = "zstd",
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_period_s: float = DEFAULT_FLUSH_PERIOD_S,
        max_bagfile_size: int = 0,
        max_bagfile_duration_s: float = 0.0,
        fsync: bool = False,
    ):
        if compression not in COMPRESSIONS:
            raise ValueError(
                f"compression must be one of {sorted(COMPRESSIONS)}, got {compression!r}"
            )
        if not int(chunk_size) > 0:
            raise ValueError(f"chunk_size must be > 0 bytes, got {chunk_size}")
        if not float(flush_period_s) > 0.0:
            raise ValueError(f"flush_period_s must be > 0 s, got {flush_period_s}")
        if int(max_bagfile_size) < 0:
            raise ValueError(f"max_bagfile_size must be >= 0 bytes, got {max_bagfile_size}")
        if not float(max_bagfile_duration_s) >= 0.0:
            raise ValueError(
                f"max_bagfile_duration_s must be >= 0 s, got {max_bagfile_duration_s}"
            )
        self.path = Path(output_dir)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.flush_period_s = float(flush_period_s)
        self.max_bagfile_size = int(max_bagfile_size)
        self.max_bagfile_duration_ns = int(float(max_bagfile_duration_s) * 1e9)
        self.fsync = bool(fsync)
        self.name = self.path.name
        self._topics: dict[str, _Topic] = {}
        self._closed_files: list[md.FileEntry] = []
        self._file: _File | None = None
        self._pending = 0
        self._last_flush = time.monotonic()
        self._closed = False
        self.error: str | None = None
        try:
            if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
                raise BagError(
                    f"output {self.path} already exists and is not an empty directory; "
                    "choose a new output path"
                )
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise BagError(f"cannot create bag directory {self.path}: {_os_reason(err)}") from None
        self._open_file()

    # ------------------------------------------------------------------ properties
    @property
    def closed(self) -> bool:
        """True after :meth:`close` or a write error."""
        return self._closed

    @property
    def message_count(self) -> int:
        """Messages accepted so far (all files)."""
        return sum(t.count for t in self._topics.values())

    @property
    def files(self) -> list[Path]:
        """Storage files so far, in order."""
        paths = [self.path / f.path for f in self._closed_files]
        if self._file is not None:
            paths.append(self._file.path)
        return paths

    @property
    def topics(self) -> dict[str, str]:
        """``{topic: msgtype}`` of the registered topics."""
        return {name: t.msgtype for name, t in self._topics.items()}

    # ------------------------------------------------------------------ API
    def add_topic(
        self,
        name: str,
        msgtype: str,
        offered_qos_profiles: str | list | tuple = (),
        type_hash: str | None = None,
        definition: str | None = None,
    ) -> None:
        """Register a topic (a channel, and a schema for a new type) in the current file.

        Parameters
        ----------
        name : str
            Topic name as it will be recorded (absolute, ``/joint_states``).
        msgtype : str
            ``pkg/msg/Type``.
        offered_qos_profiles : str or list of dict
            The publishers' QoS (YAML string or list of profile dicts).
        type_hash : str, optional
            ``RIHS01_...``; looked up from the installed type description when None.
        definition : str, optional
            The ``ros2msg`` schema text; built by :func:`schema_text` when None.

        Raises
        ------
        BagError
            If the writer is closed, the name is taken by another type, the definition cannot be
            found, or the file cannot be written.
        """
        self._check_open()
        msgtype = canonical_type_name(msgtype)
        if name in self._topics:
            if self._topics[name].msgtype != msgtype:
                raise BagError(
                    f"topic {name} is already recorded as {self._topics[name].msgtype}, "
                    f"not {msgtype}"
                )
            return
        profiles = tuple(parse_qos_profiles(list(offered_qos_profiles)
                                            if isinstance(offered_qos_profiles, tuple)
                                            else offered_qos_profiles))
        topic = _Topic(
            name=name,
            msgtype=msgtype,
            qos_profiles=profiles,
            qos_yaml=dump_qos_profiles(list(profiles)),
            type_hash=type_description_hash(msgtype) if type_hash is None else type_hash,
            definition=schema_text(msgtype) if definition is None else definition,
            encoding="ros2msg",
        )
        self._topics[name] = topic
        self._guard(self._register, topic)

    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Append one serialized (CDR) message.

        Parameters
        ----------
        topic : str
            A name registered with :meth:`add_topic`.
        data : bytes
            The serialized message, stored unchanged.
        log_time_ns : int
            Receive time in ns (node clock).
        publish_time_ns : int, optional
            Publish time in ns; ``log_time_ns`` when None.

        Raises
        ------
        BagError
            Unknown topic, closed writer, or a failed write (disk full...: the writer is then
            closed and what reached the file stays readable).
        """
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f"topic {topic} was not added to the bag (call add_topic first)")
        log_time_ns = int(log_time_ns)
        publish_time_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        self._guard(self._write, entry, data, log_time_ns, publish_time_ns)

    def flush(self) -> None:
        """Close the open chunk and pass everything written to the operating system."""
        if self._closed or self._file is None:
            return
        self._guard(self._flush)

    def split(self) -> Path | None:
        """Finish the current file and continue in a new ``_<n>.mcap`` (``~/split_bagfile``).

        Returns the finished file, or None if it held no message (then nothing changes).

        Raises
        ------
        BagError
            If the writer is closed or a file cannot be written.
        """
        self._check_open()
        if self._file is None or self._file.count == 0:
            return None
        path = self._file.path
        self._guard(self._finish_file)
        self._open_file()
        return path

    def flush_if_due(self) -> None:
        """:meth:`flush` if ``flush_period_s`` has passed since the last flush."""
        if time.monotonic() - self._last_flush >= self.flush_period_s:
            self.flush()

    def close(self) -> dict[str, Any]:
        """Finish the current file (summary, indexes) and write ``metadata.yaml``.

        Returns the bag metadata mapping. Safe to call more than once.

        Raises
        ------
        BagError
            If finishing the file or writing ``metadata.yaml`` fails.
        """
        if self._closed:
            return self._metadata()
        self._guard(self._drop_empty_last_file)
        self._guard(self._finish_file)
        self._closed = True
        meta = self._metadata()
        md.write_metadata_yaml(self.path, meta)
        return meta

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        if not self._closed:
            self.close()

    # ------------------------------------------------------------------ internals
    def _check_open(self) -> None:
        if self._closed:
            reason = f" ({self.error})" if self.error else ""
            raise BagError(f"bag {self.path} is closed{reason}")

    def _guard(self, func, *args):
        try:
            return func(*args)
        except BagError:
            raise
        except (OSError, ValueError) as err:
            path = self._file.path if self._file is not None else self.path
            self._abandon()
            self.error = (
                f"cannot write {path}: {_os_reason(err)}; recording stopped, the messages "
                f"flushed before remain readable (omni-vehicle bag recover {self.path})"
            )
            raise BagError(self.error) from None

    def _abandon(self) -> None:
        """After a write error: drop the open file without writing more into it."""
        self._closed = True
        if self._file is not None:
            try:
                self._file.stream.close()
            except (OSError, ValueError):
                pass  # the unflushed bytes are lost; what reached the file stays readable

    def _metadata(self) -> dict[str, Any]:
        files = list(self._closed_files)
        if self._file is not None and not self._closed:
            files.append(self._file.entry())
        topics = [
            md.TopicEntry(t.name, t.msgtype, t.qos_profiles, t.type_hash, t.count)
            for t in self._topics.values()
        ]
        return md.bag_metadata(topics, files)

    def _open_file(self) -> None:
        index = len(self._closed_files)
        path = self.path / f"{self.name}_{index}.mcap"
        try:
            stream = _open_output(path)
        except OSError as err:
            raise BagError(f"cannot create {path}: {_os_reason(err)}") from None
        writer = Writer(
            stream,
            chunk_size=self.chunk_size,
            compression=COMPRESSIONS[self.compression],
            enable_crcs=True,
        )
        self._file = _File(path=path, stream=stream, mcap=writer)
        self._pending = 0
        try:
            writer.start(profile="ros2", library=LIBRARY)
            writer.add_metadata(
                "rosbag2", {"serialized_metadata": md.serialized_metadata(self._metadata())}
            )
            for topic in self._topics.values():
                self._register(topic)
            self._flush()
        except (OSError, ValueError) as err:
            self._abandon()
            raise BagError(f"cannot write {path}: {_os_reason(err)}") from None

    def _register(self, topic: _Topic) -> None:
        current = self._file
        assert current is not None
        schema_id = current.schema_ids.get(topic.msgtype)
        if schema_id is None:
            schema_id = current.mcap.register_schema(
                topic.msgtype, topic.encoding, topic.definition.encode("utf-8")
            )
            current.schema_ids[topic.msgtype] = schema_id
        current.channel_ids[topic.name] = current.mcap.register_channel(
            topic.name,
            "cdr",
            schema_id,
            {"offered_qos_profiles": topic.qos_yaml, "topic_type_hash": topic.type_hash},
        )

    def _should_split(self, log_time_ns: int) -> bool:
        current = self._file
        if current is None or current.count == 0:
            return False
        if self.max_bagfile_size and current.stream.tell() + self._pending >= self.max_bagfile_size:
            return True
        return bool(
            self.max_bagfile_duration_ns
            and log_time_ns - current.start_ns >= self.max_bagfile_duration_ns
        )

    def _write(self, topic: _Topic, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        if self._should_split(log_time_ns):
            self._finish_file()
            self._open_file()
        current = self._file
        assert current is not None
        current.mcap.add_message(
            channel_id=current.channel_ids[topic.name],
            log_time=log_time_ns,
            data=data,
            publish_time=publish_time_ns,
            sequence=0,  # what rosbag2 writes
        )
        if current.count == 0:
            current.start_ns = current.end_ns = log_time_ns
        else:
            current.start_ns = min(current.start_ns, log_time_ns)
            current.end_ns = max(current.end_ns, log_time_ns)
        current.count += 1
        topic.count += 1
        self._pending += len(data) + _MESSAGE_OVERHEAD
        if time.monotonic() - self._last_flush >= self.flush_period_s:
            self._flush()

    def _flush(self) -> None:
        current = self._file
        assert current is not None
        current.mcap.flush()
        current.stream.flush()
        if self.fsync:
            os.fsync(current.stream.fileno())
        self._pending = 0
        self._last_flush = time.monotonic()

    def _drop_empty_last_file(self) -> None:
        """After a split (or snapshot), a new file that never got a message is not kept."""
        current = self._file
        if current is None or current.count or not self._closed_files:
            return
        current.stream.close()
        current.path.unlink()
        self._file = None

    def _finish_file(self) -> None:
        current = self._file
        if current is None:
            return
        entry = current.entry()
        current.mcap.add_metadata(
            "rosbag2",
            {"serialized_metadata": md.serialized_metadata(self._metadata())},
        )
        current.mcap.finish()
        current.stream.close()
        self._closed_files.append(entry)
        self._file = None
