"""Read our MCAP bags back (no rclpy) and replay them with the original timing.

:class:`BagReader` opens a bag directory (``metadata.yaml`` + ``*.mcap``) or a single
``.mcap`` file and yields :class:`BagMessage` tuples in log-time order. It also reads
bags whose writer was killed (no summary: the file is scanned).

:func:`replay` takes any iterable of messages and a ``publish`` callback, and sleeps
between messages so that they are published with the recorded spacing (divided by
``rate``). The rclpy side (a publisher per topic, ``raw`` publishing of the CDR bytes)
is left to the caller::

    with BagReader("bags/run1") as bag:
        pubs = {name: make_publisher(name, info.type) for name, info in bag.topics.items()}
        replay(bag.messages(), lambda m: pubs[m.topic].publish(m.data), rate=2.0)
"""

from __future__ import annotations

import heapq
import math
import re
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.reader import make_reader

from .qos import parse_qos_profiles

__all__ = ["BagMessage", "BagReader", "TopicInfo", "read_messages", "replay"]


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
            if meta_path.is_file():
                loaded = yaml.safe_load(meta_path.read_text(encoding="utf-8")) or {}
                self.metadata = loaded.get("rosbag2_bagfile_information")
                if self.metadata:
                    files = [self.path / Path(p).name for p in self.metadata.get("relative_file_paths", [])]
            # files written after the last metadata update (crash right after a split)
            known = {f.name for f in files}
            files += sorted((f for f in self.path.glob("*.mcap") if f.name not in known), key=_file_order)
            self.files = [f for f in files if f.is_file()]
        elif self.path.is_file():
            self.files = [self.path]
        else:
            raise FileNotFoundError(f"no bag at {str(self.path)!r}")
        if not self.files:
            raise FileNotFoundError(f"bag {str(self.path)!r} has no .mcap file")
        self._stack = ExitStack()
        self.topics: dict[str, TopicInfo] = {}
        self._scan_topics()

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
            with path.open("rb") as stream:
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
                        info.schema = schema.data.decode("utf-8")
                    if not self.metadata:
                        info.message_count += counts.get(channel.id, 0)

    # --- messages
    def _iter_file(self, path: Path, topics: list[str] | None, start_ns: int | None, stop_ns: int | None) -> Iterator[BagMessage]:
        stream = self._stack.enter_context(path.open("rb"))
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
