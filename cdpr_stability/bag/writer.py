"""Crash-safe writer of rosbag2-compatible MCAP bag directories (no rclpy).

Layout (as ``ros2 bag record -s mcap`` on Jazzy)::

    <directory>/metadata.yaml          rosbag2 metadata, version 9
    <directory>/<name>_0.mcap          profile ros2, schema ros2msg, message encoding cdr
    <directory>/<name>_1.mcap          ... when ``max_bag_size`` is exceeded

Crash safety
------------
``mcap.writer.Writer`` buffers the open chunk in memory and only writes the summary and
footer in ``finish()``; an MCAP file without a footer is rejected by rosbags (it needs
the end magic). So the writer sits on a small in-memory "tail" stream: everything the
MCAP writer emits is kept in memory until a *commit*, which writes it with one
``pwrite`` at the end of the committed data **followed by a provisional footer**
(``summary_start = 0``, the MCAP way of saying "no summary, scan the data section") and
the end magic. The next commit writes over that provisional footer. Between commits the
file on disk is therefore always a complete, valid, summary-less MCAP file.

* Every ``flush_period_s`` (background thread, and also checked on each ``write``) the
  open chunk is closed, committed and ``fsync``-ed, then ``metadata.yaml`` is rewritten
  atomically (temp file + ``fsync`` + ``rename``). A SIGKILL loses at most the messages
  of the last flush period; the bag directory stays readable by rosbags / rosbag2.
* ``close()`` writes the real summary (schemas, channels, statistics, chunk indexes),
  a ``rosbag2`` metadata record and the final footer.
* A failed write (disk full, ``EFBIG``, I/O error) rolls the file back to its last
  committed state (truncate + rewrite the provisional footer, which needs no new disk
  blocks), marks the writer failed and raises :class:`BagWriteError`. The files and
  ``metadata.yaml`` then still describe the last good flush.

Memory is bounded: at most one chunk (``chunk_size``) plus its indexes is held, and the
per-file chunk index list grows by ~100 bytes per chunk (bounded by ``max_bag_size``).

Readers without a summary read messages in file order; rosbags then requires log times
to be non-decreasing within a file, so callers should write in log-time order (the
recorder does).
"""

from __future__ import annotations

import logging
import os
import struct
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from .qos import dump_qos_profiles, parse_qos_profiles
from .schema import SchemaNotFoundError, schema_text, type_description_hash

__all__ = ["BagWriteError", "BagWriter", "COMPRESSIONS", "METADATA_VERSION"]

_LOG = logging.getLogger(__name__)

METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE, "": CompressionType.NONE}
_MAGIC = b"\x89MCAP0\r\n"
# Footer record (opcode 0x02, length 20): summary_start=0, summary_offset_start=0, crc=0.
_PROVISIONAL_TAIL = b"\x02" + struct.pack("<Q", 20) + bytes(20) + _MAGIC
_MESSAGE_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, times


class BagWriteError(RuntimeError):
    """Writing the bag failed (disk full, permission, I/O error). The writer is unusable."""


def _pwrite_all(fd: int, data: bytes | memoryview, offset: int) -> None:
    view = memoryview(data)
    while view:
        written = os.pwrite(fd, view, offset)
        if written <= 0:  # pragma: no cover - pwrite raises instead on Linux
            raise OSError("short write")
        view = view[written:]
        offset += written


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - some file systems refuse
        pass
    finally:
        os.close(fd)


class _TailStream:
    """File-like sink for ``mcap.writer.Writer`` that commits with a provisional footer."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.committed = 0  # bytes of real MCAP data on disk (the provisional tail follows)
        self.pending = bytearray()

    # --- the part of the file API that mcap.writer.Writer uses
    def write(self, data: bytes) -> int:
        self.pending += data
        return len(data)

    def tell(self) -> int:
        return self.committed + len(self.pending)

    def flush(self) -> None:
        pass

    # --- commits
    def commit(self, *, final: bool = False) -> None:
        if not self.pending and not final:
            return
        payload = bytes(self.pending) if final else bytes(self.pending) + _PROVISIONAL_TAIL
        offset = self.committed
        try:
            _pwrite_all(self.fd, payload, offset)
            if final:
                os.ftruncate(self.fd, offset + len(payload))
        except OSError:
            self._rollback(offset)
            raise
        self.committed = offset + len(self.pending)
        self.pending.clear()

    def _rollback(self, offset: int) -> None:
        """Restore the last committed state after a failed (possibly partial) write."""
        try:
            os.ftruncate(self.fd, offset)
            if offset:
                _pwrite_all(self.fd, _PROVISIONAL_TAIL, offset)
        except OSError as exc:  # pragma: no cover - nothing more we can do
            _LOG.error("could not roll back MCAP file after a failed write: %s", exc)


@dataclass
class _Topic:
    name: str
    type: str
    qos_profiles: list[dict[str, Any]]
    schema: str
    schema_encoding: str
    type_hash: str
    message_count: int = 0


@dataclass
class _FileStats:
    path: str
    message_count: int = 0
    start_ns: int | None = None
    end_ns: int | None = None

    def add(self, log_time_ns: int) -> None:
        self.message_count += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = log_time_ns if self.end_ns is None else max(self.end_ns, log_time_ns)

    def as_metadata(self) -> dict[str, Any]:
        start = self.start_ns or 0
        return {
            "path": self.path,
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": (self.end_ns - start) if self.end_ns is not None else 0},
            "message_count": self.message_count,
        }


@dataclass
class _OpenFile:
    path: Path
    fd: int
    stream: _TailStream
    mcap: McapWriter
    stats: _FileStats
    channels: dict[str, int] = field(default_factory=dict)
    schemas: dict[str, int] = field(default_factory=dict)
    unflushed_estimate: int = 0


class BagWriter:
    """Write a rosbag2 MCAP bag directory; see the module docstring for the guarantees.

    Args:
        directory: bag directory to create (must not exist, or be empty).
        compression: MCAP chunk compression, ``"zstd"``, ``"lz4"`` or ``"none"``.
        chunk_size: close a chunk once its uncompressed size exceeds this (bytes).
        max_bag_size: split into a new ``.mcap`` file once a file would exceed this many
            bytes (0: never split).
        flush_period_s: close the chunk, commit, ``fsync`` and rewrite ``metadata.yaml``
            at least this often (``None`` or 0: only on :meth:`flush` / :meth:`close`).
        background_flush: flush from a daemon thread, so an idle writer still honours
            ``flush_period_s``. Errors from that thread are re-raised by the next call and
            reported to ``on_error``.
        on_error: called (from whichever thread failed) with the :class:`BagWriteError`.
        fsync: ``fsync`` the files at each flush (turn off only for tests / benchmarks).
    """

    def __init__(
        self,
        directory: str | os.PathLike[str],
        *,
        compression: str = "zstd",
        chunk_size: int = 1024 * 1024,
        max_bag_size: int = 0,
        flush_period_s: float | None = 0.5,
        background_flush: bool = True,
        on_error: Callable[[BagWriteError], None] | None = None,
        fsync: bool = True,
        ros_distro: str = ROS_DISTRO,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of zstd, lz4, none; got {compression!r}")
        if chunk_size <= 0:
            raise ValueError("chunk_size must be positive")
        if max_bag_size < 0:
            raise ValueError("max_bag_size must be >= 0")
        if flush_period_s is not None and flush_period_s < 0:
            raise ValueError("flush_period_s must be >= 0")
        self.directory = Path(directory)
        self.name = self.directory.resolve().name
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.max_bag_size = int(max_bag_size)
        self.flush_period_s = flush_period_s or None
        self.on_error = on_error
        self.fsync = fsync
        self.ros_distro = ros_distro

        self._lock = threading.RLock()
        self._topics: dict[str, _Topic] = {}
        self._closed_files: list[_FileStats] = []
        self._file: _OpenFile | None = None
        self._error: BagWriteError | None = None
        self._closed = False
        self._dirty = False
        self._message_count = 0
        self._next_flush = time.monotonic() + (self.flush_period_s or 0.0)

        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            if any(self.directory.iterdir()):
                raise FileExistsError(f"bag directory {str(self.directory)!r} exists and is not empty")
            self._file = self._open_file(0)
            self._write_metadata()
        except OSError as exc:
            self._release()
            raise BagWriteError(f"cannot create bag {str(self.directory)!r}: {exc}") from exc

        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if background_flush and self.flush_period_s:
            self._thread = threading.Thread(target=self._flush_loop, name=f"bag-flush-{self.name}", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------ public API
    @property
    def metadata_path(self) -> Path:
        return self.directory / "metadata.yaml"

    @property
    def message_count(self) -> int:
        return self._message_count

    @property
    def files(self) -> list[Path]:
        names = [f.path for f in self._closed_files] + ([self._file.stats.path] if self._file else [])
        return [self.directory / n for n in names]

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> message type of the topics added so far."""
        return {t.name: t.type for t in self._topics.values()}

    @property
    def error(self) -> BagWriteError | None:
        """The error that made the writer unusable, if any."""
        return self._error

    @property
    def closed(self) -> bool:
        return self._closed

    def add_topic(
        self,
        name: str,
        msg_type: str,
        offered_qos_profiles: str | Sequence[Mapping[str, Any]] | None = None,
        *,
        schema: str | None = None,
        schema_encoding: str = "ros2msg",
        type_hash: str | None = None,
        allow_missing_schema: bool = False,
    ) -> None:
        """Declare a topic (idempotent for the same type).

        ``offered_qos_profiles`` is the publishers' QoS list, as a YAML string (as in the
        MCAP channel metadata) or a list of dicts (see :mod:`cdpr_stability.bag.qos`).
        ``schema`` defaults to the ros2msg text built from the ament prefix; a type whose
        ``.msg`` is missing raises :class:`SchemaNotFoundError` unless
        ``allow_missing_schema`` (then the channel is written without a schema).
        """
        with self._lock:
            self._check_usable()
            existing = self._topics.get(name)
            if existing is not None:
                if existing.type != msg_type:
                    raise ValueError(f"topic {name!r} already added with type {existing.type!r}, not {msg_type!r}")
                return
            if schema is None:
                try:
                    schema = schema_text(msg_type)
                except SchemaNotFoundError:
                    if not allow_missing_schema:
                        raise
                    schema, schema_encoding = "", ""
            topic = _Topic(
                name=name,
                type=msg_type,
                qos_profiles=parse_qos_profiles(offered_qos_profiles),
                schema=schema,
                schema_encoding=schema_encoding if schema else "",
                type_hash=type_description_hash(msg_type) if type_hash is None else type_hash,
            )
            assert self._file is not None
            self._guard(lambda: self._register(self._file, topic))
            self._topics[name] = topic
            self._dirty = True

    def write(
        self,
        topic: str,
        data: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int = 0,
    ) -> None:
        """Append one CDR-serialised message of an added topic."""
        with self._lock:
            self._check_usable()
            info = self._topics.get(topic)
            if info is None:
                raise KeyError(f"topic {topic!r} was not added (call add_topic first)")
            log_time_ns = int(log_time_ns)
            publish_time_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
            data = bytes(data)
            self._guard(lambda: self._write_locked(info, data, log_time_ns, publish_time_ns, int(sequence)))

    def flush(self) -> None:
        """Close the open chunk, commit and fsync it, rewrite ``metadata.yaml``."""
        with self._lock:
            self._check_usable()
            self._guard(self._flush_locked)

    def close(self) -> None:
        """Finish the open file (summary, footer), write the final ``metadata.yaml``.

        Idempotent. After a write error the files are left as of the last good flush and
        the error is re-raised.
        """
        self._stop_thread()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._error is not None:
                self._release()
                raise self._error
            try:
                self._guard(self._close_locked)
            finally:
                self._release()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ internals
    def _check_usable(self) -> None:
        if self._error is not None:
            raise self._error
        if self._closed:
            raise BagWriteError(f"bag {str(self.directory)!r} is closed")

    def _guard(self, action: Callable[[], None]) -> None:
        """Run ``action``; turn an OSError into a BagWriteError and fail the writer."""
        try:
            action()
        except OSError as exc:
            self._fail(exc)
            assert self._error is not None
            raise self._error from exc

    def _fail(self, exc: BaseException) -> None:
        if self._error is None:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            self._error = BagWriteError(f"cannot write bag {str(self.directory)!r}: {reason}")
            self._error.__cause__ = exc
            _LOG.debug("%s", self._error)
            if self.on_error is not None:
                try:
                    self.on_error(self._error)
                except Exception:  # pragma: no cover - never let a callback hide the error
                    _LOG.exception("bag writer on_error callback failed")

    def _open_file(self, index: int) -> _OpenFile:
        name = f"{self.name}_{index}.mcap"
        path = self.directory / name
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            stream = _TailStream(fd)
            writer = McapWriter(stream, chunk_size=self.chunk_size, compression=COMPRESSIONS[self.compression])
            writer.start(profile="ros2", library="cdpr_stability")
            stream.commit()
            opened = _OpenFile(path=path, fd=fd, stream=stream, mcap=writer, stats=_FileStats(name))
            for topic in self._topics.values():
                self._register(opened, topic)
            stream.commit()
            if self.fsync:
                os.fsync(fd)
                _fsync_dir(self.directory)
        except BaseException:
            os.close(fd)
            try:
                path.unlink()
            except OSError:
                pass
            raise
        return opened

    def _register(self, opened: _OpenFile, topic: _Topic) -> None:
        schema_id = opened.schemas.get(topic.type)
        if schema_id is None:
            if topic.schema_encoding:
                schema_id = opened.mcap.register_schema(
                    name=topic.type, encoding=topic.schema_encoding, data=topic.schema.encode("utf-8")
                )
            else:
                schema_id = 0
            opened.schemas[topic.type] = schema_id
        opened.channels[topic.name] = opened.mcap.register_channel(
            topic=topic.name,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata={
                "offered_qos_profiles": dump_qos_profiles(topic.qos_profiles),
                "topic_type_hash": topic.type_hash,
            },
        )
        opened.unflushed_estimate += len(topic.schema) + len(topic.name) + 256

    def _write_locked(self, topic: _Topic, data: bytes, log_time_ns: int, publish_time_ns: int, sequence: int) -> None:
        opened = self._file
        assert opened is not None
        size = len(data) + _MESSAGE_OVERHEAD
        if (
            self.max_bag_size
            and opened.stats.message_count
            and opened.stream.committed + opened.unflushed_estimate + size > self.max_bag_size
        ):
            self._rollover_locked()
            opened = self._file
            assert opened is not None
        opened.mcap.add_message(
            channel_id=opened.channels[topic.name],
            log_time=log_time_ns,
            data=data,
            publish_time=publish_time_ns,
            sequence=sequence,
        )
        opened.unflushed_estimate += size
        topic.message_count += 1
        opened.stats.add(log_time_ns)
        self._message_count += 1
        self._dirty = True
        if opened.stream.pending:  # the MCAP writer closed a full chunk: put it on disk now
            opened.stream.commit()
            opened.unflushed_estimate = 0
        if self.flush_period_s and time.monotonic() >= self._next_flush:
            self._flush_locked()

    def _flush_locked(self) -> None:
        opened = self._file
        assert opened is not None
        opened.mcap.flush()  # closes the open chunk (if it has messages) into the stream
        opened.stream.commit()
        opened.unflushed_estimate = 0
        if self.fsync:
            os.fsync(opened.fd)
        if self._dirty:
            self._write_metadata()
            self._dirty = False
        self._next_flush = time.monotonic() + (self.flush_period_s or 0.0)

    def _finish_file(self, opened: _OpenFile) -> None:
        opened.mcap.add_metadata(
            "rosbag2",
            {"serialized_metadata": yaml.safe_dump(self._metadata_dict(), sort_keys=False)},
        )
        opened.mcap.finish()
        opened.stream.commit(final=True)
        if self.fsync:
            os.fsync(opened.fd)
        os.close(opened.fd)
        opened.fd = -1

    def _rollover_locked(self) -> None:
        opened = self._file
        assert opened is not None
        index = len(self._closed_files) + 1
        self._finish_file(opened)
        self._closed_files.append(opened.stats)
        self._file = None
        self._file = self._open_file(index)
        self._write_metadata()
        self._dirty = False

    def _close_locked(self) -> None:
        opened = self._file
        assert opened is not None
        self._finish_file(opened)
        self._write_metadata()

    def _release(self) -> None:
        if self._file is not None and self._file.fd >= 0:
            try:
                os.close(self._file.fd)
            except OSError:  # pragma: no cover
                pass
            self._file.fd = -1

    def _stop_thread(self) -> None:
        thread = getattr(self, "_thread", None)
        if thread is not None:
            self._stop.set()
            if thread is not threading.current_thread():
                thread.join()
            self._thread = None

    def _flush_loop(self) -> None:
        assert self.flush_period_s
        while not self._stop.wait(self.flush_period_s):
            with self._lock:
                if self._closed or self._error is not None:
                    return
                if time.monotonic() < self._next_flush - 1e-3:
                    continue
                try:
                    self._flush_locked()
                except OSError as exc:
                    self._fail(exc)
                    return
                except Exception as exc:  # pragma: no cover - a bug; still report it
                    self._fail(exc)
                    return

    # ------------------------------------------------------------------ metadata.yaml
    def _all_file_stats(self) -> list[_FileStats]:
        return self._closed_files + ([self._file.stats] if self._file is not None else [])

    def _metadata_dict(self) -> dict[str, Any]:
        files = self._all_file_stats()
        starts = [f.start_ns for f in files if f.start_ns is not None]
        ends = [f.end_ns for f in files if f.end_ns is not None]
        start = min(starts) if starts else 0
        duration = (max(ends) - start) if ends else 0
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self._message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": [dict(p) for p in t.qos_profiles],
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path for f in files],
            "files": [f.as_metadata() for f in files],
            "custom_data": {},
            "ros_distro": self.ros_distro,
        }

    def _write_metadata(self) -> None:
        text = yaml.safe_dump({"rosbag2_bagfile_information": self._metadata_dict()}, sort_keys=False)
        tmp = self.directory / ".metadata.yaml.tmp"
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            try:
                _pwrite_all(fd, text.encode("utf-8"), 0)
                if self.fsync:
                    os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, self.metadata_path)
        except OSError:
            try:
                tmp.unlink()
            except OSError:
                pass
            raise
        if self.fsync:
            _fsync_dir(self.directory)
