"""What a damaged MCAP recording still holds, read as a stream without its index.

A recorder that is killed leaves an MCAP without its summary, footer and end
magic (and a rosbag2 directory without ``metadata.yaml``): the indexed readers
refuse it. The records up to the damage are intact, so they are read in file
order with the mcap library's :class:`~mcap.stream_reader.StreamReader`; a chunk
that does not decompress is skipped and reading goes on; the first unreadable
record ends the file.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
import struct
from typing import Iterable, Iterator

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk, StreamReader
import numpy as np

__all__ = ['mcap_files', 'Recovery']

#: Messages per yielded block (bounds the raw bytes held at once).
BLOCK = 50_000
#: What a damaged record raises while being parsed.
DAMAGE = (McapError, struct.error, ValueError, UnicodeDecodeError, EOFError, MemoryError)


def mcap_files(path: Path) -> list[Path]:
    """Return the MCAP files of a bare ``.mcap`` path or of a rosbag2 directory, by name."""
    path = Path(path)
    if path.is_dir():
        return sorted(path.glob('*.mcap'))
    return [path] if path.suffix == '.mcap' and path.is_file() else []


def _runs_past_the_end(file: Path, start: int, size: int) -> bool:
    """Whether the record at ``start`` (opcode, uint64 length, body) ends past ``size``.

    A cut inside a record's own fields makes the mcap library fail on a short
    read of whatever field it reached, not always with ``EndOfFile``.
    """
    with file.open('rb') as stream:
        stream.seek(start)
        head = stream.read(9)
    return len(head) < 9 or start + 9 + struct.unpack('<Q', head[1:])[0] > size


@dataclass
class Recovery:
    """Reads the complete messages of damaged MCAP files and says what it found.

    Attributes:
        files: The files, read in turn.
        reason: Why the indexed reader refused them.
        counts: Messages recovered per topic.
        types: Message type of each topic seen.
        spans: Earliest and latest log time (ns) recovered per topic (the file
            order need not be log-time order).
        skipped: One line per chunk that could not be read (skipped).
        stopped: Where and why reading ended before a file's footer, or None.
    """

    files: tuple[Path, ...]
    reason: str = ''
    counts: Counter[str] = field(default_factory=Counter)
    types: dict[str, str] = field(default_factory=dict)
    spans: dict[str, list[int]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    stopped: list[str] = field(default_factory=list)

    def blocks(self, topics: Iterable[str]) -> Iterator[tuple[str, list[bytes], np.ndarray]]:
        """Yield (topic, raw messages, log times) blocks of ``topics``, in file order."""
        wanted = set(topics)
        raws: dict[str, list[bytes]] = {}
        times: dict[str, list[int]] = {}
        for file in self.files:
            for topic, log_time, data in self._messages(file):
                self.counts[topic] += 1
                if topic not in wanted:
                    continue
                raws.setdefault(topic, []).append(data)
                times.setdefault(topic, []).append(log_time)
                if len(raws[topic]) >= BLOCK:
                    yield self._block(topic, raws.pop(topic), times.pop(topic))
        for topic, block in raws.items():
            yield self._block(topic, block, times[topic])

    def _block(self, topic: str, raws: list[bytes], times: list[int]
               ) -> tuple[str, list[bytes], np.ndarray]:
        """One block to yield; widens the topic's log-time span by it."""
        log_times = np.array(times, dtype=np.int64)
        low, high = int(log_times.min()), int(log_times.max())
        span = self.spans.setdefault(topic, [low, high])
        span[0], span[1] = min(span[0], low), max(span[1], high)
        return topic, raws, log_times

    def _messages(self, file: Path) -> Iterator[tuple[str, int, bytes]]:
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, int]] = {}
        size = file.stat().st_size
        with open(file, 'rb') as stream:
            records = StreamReader(stream, emit_chunks=True).records
            start = stream.tell()
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    return
                except DAMAGE as error:
                    self.stopped.append(self._where(file, start, size, error))
                    return
                inner = [record]
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception as error:  # noqa: B902 - any codec or CRC error
                        self.skipped.append(f'{file.name}: chunk at byte {start} '
                                            f'({type(error).__name__}: {error})')
                        inner = []
                for item in inner:
                    if isinstance(item, Schema):
                        schemas[item.id] = item.name
                    elif isinstance(item, Channel):
                        channels[item.id] = (item.topic, item.schema_id)
                    elif isinstance(item, Message) and item.channel_id in channels:
                        topic, schema = channels[item.channel_id]
                        self.types.setdefault(topic, schemas.get(schema, ''))
                        yield topic, item.log_time, item.data
                start = stream.tell()

    @staticmethod
    def _where(file: Path, start: int, size: int, error: Exception) -> str:
        if start >= size:
            return f'{file.name} ends at byte {size} without its summary and footer'
        if isinstance(error, EndOfFile) or _runs_past_the_end(file, start, size):
            return (f'{file.name} ends at byte {size} inside a record that starts at byte '
                    f'{start} (recording cut there)')
        reason = f'{type(error).__name__}: {error}' if str(error) else type(error).__name__
        return f'{file.name} is unreadable from byte {start} of {size} ({reason})'

    def summary(self, topic: str) -> str:
        """One sentence on what was recovered of ``topic``, for the ``truncated_bag`` warning."""
        opening = (f'recovered {self.counts[topic]} messages of {topic} by reading the '
                   'recording as a stream')
        if topic in self.spans:
            first, last = self.spans[topic]
            opening += f', up to {(last - first) * 1e-9:.6g} s after its first'
        parts = [f'{opening} (the indexed reader said: {self.reason})' if self.reason
                 else opening]
        parts += self.stopped
        if self.skipped:
            parts.append(f'{len(self.skipped)} unreadable chunk(s) skipped: '
                         + '; '.join(self.skipped))
        return '; '.join(parts)
