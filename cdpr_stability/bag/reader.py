"""Read our MCAP bags back (no rclpy) and replay them with the original timing.

:class:`BagReader` opens a bag directory (``metadata.yaml`` + ``*.mcap``) or a single
``.mcap`` file and yields :class:`BagMessage` tuples in log-time order. It also reads
bags whose writer was killed (no summary: the file is scanned).

:func:`replay` takes any iterable of messages and a ``publish`` callback, and sleeps
between messages so that they are published with the recorded spacing (divided by
``rate``). The rclpy side (a publisher per topic, ``raw`` publishing of the CDR bytes)
is left to the caller.

A bag comes from outside: anything unreadable (a missing path, an empty directory, a broken
``metadata.yaml``, an empty, garbage or truncated ``.mcap``) raises :class:`BagReadError`, a
``ValueError`` with a one-line message. Memory stays bounded: a record or chunk declaring more
bytes than its file holds, or a chunk above ``MAX_CHUNK_BYTES`` uncompressed, is refused instead
of allocated::

    with BagReader("bags/run1") as bag:
        pubs = {name: make_publisher(name, info.type) for name, info in bag.topics.items()}
        replay(bag.messages(), lambda m: pubs[m.topic].publish(m.data), rate=2.0)
"""

from __future__ import annotations

import heapq
import math
import os
import re
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import mcap.stream_reader
from mcap.reader import make_reader

from cdpr_stability.rosenv import InputError, load_yaml_text, read_text_file

from .qos import parse_qos_profiles

__all__ = ["BagMessage", "BagNotFoundError", "BagReadError", "BagReader", "TopicInfo", "read_messages", "replay"]

MAX_METADATA_BYTES = 16 << 20
MAX_CHUNK_BYTES = 256 << 20  # uncompressed; our writer closes chunks at 1 MiB


class BagReadError(ValueError):
    """The bag cannot be read (the message is one line naming the file and the problem)."""


class BagNotFoundError(BagReadError, FileNotFoundError):
    """No bag at the path."""


class _BoundedFile:
    """A read-only file whose reads never ask for more than what is left in it: a record that
    declares a multi-GB length in a small (truncated or forged) file gets a short read, not a
    multi-GB buffer. (Not an ``io.RawIOBase``: mcap would wrap it in a BufferedReader that closes it.)"""

    def __init__(self, path: Path) -> None:
        self._file = path.open("rb")
        self.size = os.fstat(self._file.fileno()).st_size

    def __enter__(self) -> _BoundedFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def read(self, size: int | None = -1) -> bytes:
        left = max(0, self.size - self._file.tell())
        return self._file.read(left if size is None or size < 0 else min(size, left))

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._file.seek(offset, whence)

    def tell(self) -> int:
        return self._file.tell()

    def close(self) -> None:
        self._file.close()


_chunk_data_stream = mcap.stream_reader.get_chunk_data_stream


def _bounded_chunk_data_stream(chunk, validate_crc: bool = False):
    """mcap's chunk decompression, refusing chunks whose declared size would be a huge allocation."""
    declared = chunk.uncompressed_size
    if chunk.compression == "zstd":
        import zstandard

        try:
            declared = max(declared, zstandard.frame_content_size(chunk.data))
        except zstandard.ZstdError as error:
            raise BagReadError(f"a zstd chunk is corrupt: {error}") from None
    if declared > MAX_CHUNK_BYTES:
        raise BagReadError(f"a chunk declares {declared} bytes uncompressed (at most {MAX_CHUNK_BYTES})")
    return _chunk_data_stream(chunk, validate_crc=validate_crc)


# every chunk the mcap reader decodes goes through it (breakup_chunk looks the function up at call time)
mcap.stream_reader.get_chunk_data_stream = _bounded_chunk_data_stream


def _unreadable(path: Path, error: BaseException) -> BagReadError:
    if isinstance(error, BagReadError):
        return BagReadError(f"{path}: {error}")
    text = " ".join(str(error).split())[:200] or type(error).__name__
    return BagReadError(f"{path}: not a readable MCAP file ({type(error).__name__}: {text})")


class BagMessage(NamedTuple):
    """One recorded message: CDR bytes plus its topic, type and times (ns)."""

    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass
class TopicInfo:
    """What the bag knows about a topic."""

    name: str
    type: str
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    schema: str = ""
    type_description_hash: str = ""
    message_count: int = 0


_INDEX = re.compile(r"_(\d+)\.mcap$")


def _file_order(path: Path) -> tuple[int, str]:
    match = _INDEX.search(path.name)
    return (int(match.group(1)) if match else -1, path.name)


class BagReader:
    """Reader of a bag directory or a single ``.mcap`` file (use as a context manager)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.metadata: dict[str, Any] | None = None
        if self.path.is_dir():
            meta_path = self.path / "metadata.yaml"
            files: list[Path] = []
            if meta_path.exists():
                self.metadata = _load_metadata(meta_path)
                files = [self.path / Path(str(p)).name for p in self.metadata.get("relative_file_paths") or []]
            # files written after the last metadata update (crash right after a split)
            known = {f.name for f in files}
            files += sorted((f for f in self.path.glob("*.mcap") if f.name not in known), key=_file_order)
            self.files = [f for f in files if f.is_file()]
        elif self.path.is_file():
            self.files = [self.path]
        else:
            raise BagNotFoundError(f"no bag at {str(self.path)!r}")
        if not self.files:
            raise BagReadError(f"bag {str(self.path)!r} has no .mcap file")
        empty = [f for f in self.files if f.stat().st_size == 0]
        if empty:
            raise BagReadError(f"{empty[0]}: empty file, not an MCAP file")
        self._stack = ExitStack()
        self.topics: dict[str, TopicInfo] = {}
        try:
            self._scan_topics()
        except BagReadError:
            raise
        except (KeyError, TypeError, AttributeError) as error:
            raise BagReadError(f"{self.path}: metadata.yaml: malformed topic entry ({type(error).__name__}: "
                               f"{error})") from None

    # --- context manager
    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stack.close()

    # --- topics
    def _scan_topics(self) -> None:
        if self.metadata:
            for entry in self.metadata.get("topics_with_message_count", []):
                meta = entry["topic_metadata"]
                self.topics[meta["name"]] = TopicInfo(
                    name=meta["name"],
                    type=meta["type"],
                    offered_qos_profiles=parse_qos_profiles(meta.get("offered_qos_profiles")),
                    type_description_hash=meta.get("type_description_hash", ""),
                    message_count=int(entry.get("message_count", 0)),
                )
        for path in self.files:
            try:
                self._scan_file(path)
            except Exception as error:  # noqa: BLE001 - any defect of the file: one line, no traceback
                raise _unreadable(path, error) from None

    def _scan_file(self, path: Path) -> None:
        with _BoundedFile(path) as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is not None:
                schemas = summary.schemas
                channels = summary.channels.values()
                counts = summary.statistics.channel_message_counts if summary.statistics else {}
            else:  # killed writer: no summary, scan for schema and channel records
                schemas, chan, counts = {}, {}, {}
                for schema, channel, _ in reader.iter_messages(log_time_order=False):
                    chan[channel.id] = channel
                    counts[channel.id] = counts.get(channel.id, 0) + 1
                    if schema is not None:
                        schemas[schema.id] = schema
                channels = chan.values()
            for channel in channels:
                schema = schemas.get(channel.schema_id)
                info = self.topics.get(channel.topic)
                if info is None:
                    info = self.topics[channel.topic] = TopicInfo(
                        name=channel.topic,
                        type=schema.name if schema else "",
                        offered_qos_profiles=parse_qos_profiles(channel.metadata.get("offered_qos_profiles")),
                        type_description_hash=channel.metadata.get("topic_type_hash", ""),
                    )
                    if not self.metadata:
                        info.message_count = 0
                if not info.schema and schema is not None:
                    info.schema = schema.data.decode("utf-8", errors="replace")
                if not self.metadata:
                    info.message_count += counts.get(channel.id, 0)

    # --- messages
    def _iter_file(self, path: Path, topics: list[str] | None, start_ns: int | None, stop_ns: int | None) -> Iterator[BagMessage]:
        stream = self._stack.enter_context(_BoundedFile(path))
        try:
            yield from self._read_file(path, stream, topics, start_ns, stop_ns)
        except BagReadError:
            raise
        except Exception as error:  # noqa: BLE001 - a defect found while reading: one line
            raise _unreadable(path, error) from None

    def _read_file(self, path: Path, stream, topics, start_ns, stop_ns) -> Iterator[BagMessage]:
        reader = make_reader(stream)
        # With a summary the chunk index gives log-time order cheaply. A file whose writer
        # was killed has none: stream it in file order instead of sorting it in memory
        # (our writers append in log-time order, see BagWriter).
        indexed = reader.get_summary() is not None
        for schema, channel, message in reader.iter_messages(
            topics=topics, starting_at=start_ns, ending_before=stop_ns, log_time_order=indexed
        ):
            yield BagMessage(
                topic=channel.topic,
                type=schema.name if schema is not None else self.topics.get(channel.topic, TopicInfo("", "")).type,
                data=bytes(message.data),
                log_time_ns=message.log_time,
                publish_time_ns=message.publish_time,
            )

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages of all files merged in log-time order (``stop_ns`` exclusive)."""
        selected = None if topics is None else list(topics)
        iterators = [self._iter_file(p, selected, start_ns, stop_ns) for p in self.files]
        yield from heapq.merge(*iterators, key=lambda m: m.log_time_ns)

    def __iter__(self) -> Iterator[BagMessage]:
        return self.messages()


def _load_metadata(meta_path: Path) -> dict[str, Any]:
    """``rosbag2_bagfile_information`` of a ``metadata.yaml``; :class:`BagReadError` if it is unusable."""
    try:
        loaded = load_yaml_text(read_text_file(meta_path, "rosbag2 metadata", MAX_METADATA_BYTES),
                                str(meta_path))
    except InputError as error:
        raise BagReadError(str(error)) from None
    info = loaded.get("rosbag2_bagfile_information") if isinstance(loaded, dict) else None
    if not isinstance(info, dict):
        raise BagReadError(f"{meta_path}: not rosbag2 metadata (no rosbag2_bagfile_information mapping)")
    for key, kind in (("relative_file_paths", list), ("topics_with_message_count", list)):
        if info.get(key) is not None and not isinstance(info[key], kind):
            raise BagReadError(f"{meta_path}: {key} must be a list, got {type(info[key]).__name__}")
    for entry in info.get("topics_with_message_count") or []:
        meta = entry.get("topic_metadata") if isinstance(entry, dict) else None
        if not (isinstance(meta, dict) and isinstance(meta.get("name"), str) and isinstance(meta.get("type"), str)):
            raise BagReadError(f"{meta_path}: a topic entry without topic_metadata name and type: {str(entry)[:80]}")
    return info


def read_messages(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Convenience generator over :meth:`BagReader.messages`."""
    with BagReader(path) as bag:
        yield from bag.messages(topics)


def replay(
    messages: Iterable[BagMessage],
    publish: Callable[[BagMessage], Any],
    *,
    rate: float = 1.0,
    stop: threading.Event | None = None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], Any] | None = None,
) -> int:
    """Call ``publish(msg)`` for each message, reproducing the recorded timing.

    Message ``k`` is published at ``t0 + (log_time_k - log_time_0) / rate`` on ``clock``
    (so delays do not accumulate). ``rate=2`` plays twice as fast; ``rate=math.inf``
    publishes as fast as possible. Setting ``stop`` ends the replay early (also while
    waiting). Returns the number of messages published.
    """
    if not rate > 0:
        raise ValueError(f"rate must be > 0, got {rate!r}")
    if sleep is None:
        sleep = stop.wait if stop is not None else time.sleep
    count = 0
    first_log: int | None = None
    start_wall = 0.0
    for msg in messages:
        if stop is not None and stop.is_set():
            break
        if first_log is None:
            first_log = msg.log_time_ns
            start_wall = clock()
        elif not math.isinf(rate):
            target = start_wall + (msg.log_time_ns - first_log) / 1e9 / rate
            delay = target - clock()
            if delay > 0:
                sleep(delay)
                if stop is not None and stop.is_set():
                    break
        publish(msg)
        count += 1
    return count
