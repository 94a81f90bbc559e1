"""Who may talk to whom: the publisher rules the monitor and the plant enforce, and request accounting.

DDS security (SROS2) is not available from the PyPI wheels, so any process on the DDS domain can
publish on any topic.  The application defends itself with what the ROS graph tells it: the fully
qualified names of the nodes behind the publishers of a topic.  A rule names the one node allowed to
publish a topic; anything else (another node, a second publisher, a publisher whose node is not
identified yet) is a violation, described in one line.  Pure Python: the nodes feed it the graph.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

#: rmw's placeholder for a node not yet identified by discovery (its endpoints are known first).
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"


def qualified_name(namespace: str, name: str) -> str:
    """'/ns' + '/' + 'name' → '/ns/name' (the root namespace gives '/name')."""
    return namespace.rstrip("/") + "/" + name


@dataclass(frozen=True)
class PublisherRule:
    """Only ``owner`` (a fully qualified node name) may publish ``topic``; ``required``: it must, too."""

    topic: str
    owner: str
    required: bool = False

    def violation(self, publishers: Sequence[str]) -> str:
        """'' if the publisher list obeys the rule, else why not (one line).

        ``publishers``: one fully qualified node name per publisher endpoint (a node with two
        publishers on the topic appears twice: two writers are two sources)."""
        if not publishers:
            return f"no publisher on {self.topic} (expected {self.owner})" if self.required else ""
        foreign = [p for p in publishers if p != self.owner]
        if foreign:
            names = ", ".join(sorted(_display(p) for p in foreign))
            return f"{self.topic} is also published by {names} (only {self.owner} may)"
        if len(publishers) > 1:
            return f"{self.topic} has {len(publishers)} publishers in {self.owner} (a second monitor?)"
        return ""

    def only_unidentified(self, publishers: Sequence[str]) -> bool:
        """True if every foreign publisher is one whose node is not identified yet (discovery lag)."""
        foreign = [p for p in publishers if p != self.owner]
        return bool(foreign) and all(p.endswith("/" + UNKNOWN_NODE) for p in foreign) and \
            len(publishers) - len(foreign) <= 1


def first_violation(rules: Iterable[PublisherRule], publishers_of) -> tuple[str, str]:
    """(the first rule violated, the first one violated only by publishers not identified yet), given
    ``publishers_of(topic) -> [qualified node names]``; '' where there is none.  The second is discovery
    lag until proven otherwise: the caller decides how long to tolerate it."""
    unidentified = ""
    for rule in rules:
        publishers = publishers_of(rule.topic)
        text = rule.violation(publishers)
        if text and rule.only_unidentified(publishers):
            unidentified = unidentified or text
        elif text:
            return text, unidentified
    return "", unidentified


def duplicate_nodes(name: str, nodes: Iterable[str]) -> str:
    """'' unless the fully qualified node ``name`` appears more than once in the graph (two monitors)."""
    count = sum(1 for node in nodes if node == name)
    return f"{count} nodes named {name} in the graph (a second monitor?)" if count > 1 else ""


def _display(name: str) -> str:
    return "an unidentified node" if name.endswith("/" + UNKNOWN_NODE) else name


class SequenceGapCounter:
    """Estimates requests lost before they were read, from DDS publication sequence numbers.

    Each DDS writer numbers its samples 1, 2, 3, ...; a reader that receives s after s' (same writer)
    missed s − s' − 1 samples (e.g. overwritten in its KEEP_LAST history).  rclpy does not say which
    writer sent a sample, so samples are assigned to the stream whose last number is the largest one
    below s (a new stream when none is); with interleaved writers whose counters cross, single gaps can
    be attributed to the wrong stream, but their total is still counted.  ``max_streams`` bounds the
    memory (the stream with the smallest last number is forgotten first)."""

    def __init__(self, max_streams: int = 32) -> None:
        self.max_streams = max_streams
        self._last: list[int] = []
        self.lost = 0

    def observe(self, sequence_number: int | None) -> int:
        """Account one received sample; returns the number of samples found missing before it."""
        if not sequence_number or sequence_number < 0:
            return 0   # the rmw gives no number: nothing to learn
        best = -1
        for i, last in enumerate(self._last):
            if last < sequence_number and (best < 0 or last > self._last[best]):
                best = i
        if best < 0:
            if len(self._last) >= self.max_streams:
                self._last.remove(min(self._last))
            self._last.append(sequence_number)
            # a new writer starts at 1; a stream first seen at n > 1 already lost nothing we could have read
            return 0
        missing = sequence_number - self._last[best] - 1
        self._last[best] = sequence_number
        self.lost += missing
        return missing
