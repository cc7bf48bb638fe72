"""An MCAP writer that takes whole blocks of messages (MCAP specification, version 0).

Per-message writers (the mcap library's ``Writer.add_message``, rosbags'
``Writer.write``) cost microseconds a message; a replay writes millions. Here a
block of equal-size messages becomes its Message records in one numpy
operation, and chunks are compressed and checksummed in worker threads (zstd
and crc32 release the GIL) while the caller builds the next block.

The file is complete by the specification: header; schemas and channels in the
data section; zstd chunks, each followed by its message indexes; a metadata
record; data end with the data-section CRC; a summary section with schemas,
channels, chunk indexes, metadata index and statistics, summary offsets for
each group, and the footer with the summary CRC.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
import struct
from typing import BinaryIO, Optional, Sequence, Union
import zlib

import numpy as np
import zstandard

__all__ = ['McapWriter', 'message_records', 'MessageBlock', 'Messages']

MAGIC = b'\x89MCAP0\r\n'
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = range(1, 9)
STATISTICS, METADATA, METADATA_INDEX, SUMMARY_OFFSET, DATA_END = range(0x0B, 0x10)
#: Opcode, record length, channel id, sequence, log time, publish time.
MESSAGE_HEADER = 31
#: Chunks compressed ahead of the file, at most (bounds the memory held).
PENDING_CHUNKS = 8


def _string(text: str) -> bytes:
    data = text.encode()
    return struct.pack('<I', len(data)) + data


def _prefixed(data: bytes) -> bytes:
    return struct.pack('<I', len(data)) + data


def _string_map(values: dict[str, str]) -> bytes:
    return _prefixed(b''.join(_string(k) + _string(v) for k, v in values.items()))


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack('<BQ', opcode, len(body)) + body


@dataclass(frozen=True)
class MessageBlock:
    """T messages of one size, built in place as MCAP Message records.

    Attributes:
        records: (T, 31 + L) uint8: each row a record header, then the message.
    """

    records: np.ndarray

    @classmethod
    def empty(cls, count: int, size: int) -> MessageBlock:
        """Room for ``count`` messages of ``size`` bytes (fill :attr:`messages`)."""
        return cls(np.empty((count, MESSAGE_HEADER + size), dtype=np.uint8))

    @property
    def messages(self) -> np.ndarray:
        """(T, L) view of the messages."""
        return self.records[:, MESSAGE_HEADER:]

    def __len__(self) -> int:
        return int(self.records.shape[0])

    def __getitem__(self, rows: Union[slice, np.ndarray]) -> MessageBlock:
        return MessageBlock(self.records[rows])


Messages = Union[MessageBlock, np.ndarray, Sequence[bytes]]


def message_records(channel: int, log_times: np.ndarray, messages: Messages,
                    sequence: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Message records of one channel, publish time = log time.

    Args:
        channel: Channel id.
        log_times: (T,) log times (ns).
        messages: A :class:`MessageBlock`, a (T, L) uint8 array (one message a
            row) or T byte strings.
        sequence: Sequence number of the first message (then counting up).

    Returns:
        The records back to back (a uint8 array), and (T + 1,) offsets of each
        record in them.
    """
    times = np.ascontiguousarray(log_times, dtype='<u8')
    count = times.size
    if isinstance(messages, np.ndarray):
        block = MessageBlock.empty(count, messages.shape[1] if messages.ndim == 2 else 0)
        block.messages[:] = messages.reshape(count, -1)
        messages = block
    if isinstance(messages, MessageBlock):
        lengths = np.full(count, messages.records.shape[1] - MESSAGE_HEADER, np.int64)
    else:
        lengths = np.fromiter((len(m) for m in messages), dtype=np.int64, count=count)
    # Built apart and copied once: column writes into rows hundreds of bytes
    # apart would each miss the cache on every row.
    headers = np.empty((count, MESSAGE_HEADER), dtype=np.uint8)
    headers[:, 0] = MESSAGE
    headers[:, 1:9] = (lengths + MESSAGE_HEADER - 9).astype('<u8').view(np.uint8).reshape(-1, 8)
    headers[:, 9:11] = np.frombuffer(struct.pack('<H', channel), dtype=np.uint8)
    sequences = (np.arange(count, dtype=np.int64) + sequence) % (1 << 32)
    headers[:, 11:15] = sequences.astype('<u4').view(np.uint8).reshape(-1, 4)
    stamp = times.view(np.uint8).reshape(-1, 8)
    headers[:, 15:23] = stamp
    headers[:, 23:31] = stamp
    offsets = np.zeros(count + 1, dtype=np.int64)
    np.cumsum(lengths + MESSAGE_HEADER, out=offsets[1:])
    if isinstance(messages, MessageBlock):
        messages.records[:, :MESSAGE_HEADER] = headers
        return np.ascontiguousarray(messages.records).reshape(-1), offsets
    heads = headers.tobytes()
    return np.frombuffer(b''.join(part for k, data in enumerate(messages) for part in (
        heads[k * MESSAGE_HEADER:(k + 1) * MESSAGE_HEADER], data)), np.uint8), offsets


def _compress(records: np.ndarray, level: int) -> tuple[bytes, int]:
    data = records.data  # the buffer of the (contiguous) records, not a copy
    return zstandard.ZstdCompressor(level=level).compress(data), zlib.crc32(data)


@dataclass
class _Channel:
    topic: str
    schema: int
    encoding: str
    metadata: dict[str, str]
    count: int = 0


@dataclass
class _Chunk:
    """A chunk waiting for its compressed bytes."""

    channel: int
    start: int
    end: int
    size: int
    index: bytes  # message index entries (log time, offset), packed
    compressed: Future[tuple[bytes, int]]


@dataclass
class McapWriter:
    """Writes one MCAP file to a binary stream.

    Args:
        stream: Open binary stream, positioned at its start.
        profile: Header profile (``ros2`` for rosbag2).
        library: Header library string.
        chunk_size: Uncompressed bytes per chunk, about.
        level: zstd compression level. The default, -7, compresses estimates
            (mostly float mantissas) about 2x faster than level -1 for files
            about 6 % larger (10-minute replay: 516 against 487 MB).
        threads: Compression threads.
    """

    stream: BinaryIO
    profile: str = 'ros2'
    library: str = 'sihd_ros'
    chunk_size: int = 1 << 20
    level: int = -7
    threads: int = 2
    schemas: list[tuple[str, str, bytes]] = field(default_factory=list)
    channels: list[_Channel] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._crc = 0
        self._position = 0
        self._chunk_indexes: list[bytes] = []
        self._metadata: list[tuple[int, int, str]] = []
        self._pending: deque[_Chunk] = deque()
        self._pool = ThreadPoolExecutor(max(1, self.threads), thread_name_prefix='mcap')
        self._start, self._end = 2 ** 64 - 1, 0
        self._data(MAGIC + _record(HEADER, _string(self.profile) + _string(self.library)))

    def _data(self, data: bytes) -> None:
        """Write bytes of the data section (they enter its CRC)."""
        self.stream.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._position += len(data)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema; returns its id (from 1)."""
        self.schemas.append((name, encoding, data))
        self._data(self._schema_record(len(self.schemas)))
        return len(self.schemas)

    def add_channel(self, topic: str, schema: int, encoding: str,
                    metadata: Optional[dict[str, str]] = None) -> int:
        """Add a channel; returns its id (from 1, as the mcap library and rosbags)."""
        self.channels.append(_Channel(topic, schema, encoding, dict(metadata or {})))
        self._data(self._channel_record(len(self.channels)))
        return len(self.channels)

    def _schema_record(self, schema: int) -> bytes:
        name, encoding, data = self.schemas[schema - 1]
        return _record(SCHEMA, struct.pack('<H', schema) + _string(name) + _string(encoding)
                       + _prefixed(data))

    def _channel_record(self, channel: int) -> bytes:
        c = self.channels[channel - 1]
        return _record(CHANNEL, struct.pack('<HH', channel, c.schema) + _string(c.topic)
                       + _string(c.encoding) + _string_map(c.metadata))

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """Add a Metadata record (indexed in the summary)."""
        record = _record(METADATA, _string(name) + _string_map(values))
        self.flush()
        self._metadata.append((self._position, len(record), name))
        self._data(record)

    def write(self, channel: int, log_times: np.ndarray, messages: Messages) -> None:
        """Write messages of one channel, in the order given; publish time = log time.

        Args:
            channel: Channel id.
            log_times: (T,) log times (ns).
            messages: A :class:`MessageBlock`, a (T, L) uint8 array (one message
                a row) or T byte strings.
        """
        times = np.asarray(log_times, dtype=np.int64)
        if times.size == 0:
            return
        state = self.channels[channel - 1]
        records, offsets = message_records(channel, times, messages, state.count)
        state.count += times.size
        self._start = min(self._start, int(times.min()))
        self._end = max(self._end, int(times.max()))
        # Cut at message boundaries into chunks of about chunk_size bytes.
        cuts = np.unique(np.searchsorted(offsets, np.arange(0, offsets[-1], self.chunk_size)))
        cuts = np.r_[cuts[cuts < times.size], times.size]
        for first, last in zip(cuts[:-1].tolist(), cuts[1:].tolist()):
            base = int(offsets[first])
            data = records[base:int(offsets[last])]  # a view: compressed in a thread
            part = times[first:last]
            index = np.column_stack([part.astype('<u8'), (offsets[first:last] - base)
                                     .astype('<u8')])
            self._pending.append(_Chunk(channel, int(part.min()), int(part.max()), len(data),
                                        index.tobytes(),
                                        self._pool.submit(_compress, data, self.level)))
            self.flush(PENDING_CHUNKS)

    def flush(self, keep: int = 0) -> None:
        """Write the chunks compressed so far, in order, waiting for all but ``keep``."""
        while len(self._pending) > keep or (self._pending and self._pending[0].compressed.done()):
            chunk = self._pending.popleft()
            compressed, crc = chunk.compressed.result()
            start = self._position
            head = (struct.pack('<QQQI', chunk.start, chunk.end, chunk.size, crc)
                    + _string('zstd') + struct.pack('<Q', len(compressed)))
            self._data(struct.pack('<BQ', CHUNK, len(head) + len(compressed)) + head)
            self._data(compressed)
            index_start = self._position
            self._data(_record(MESSAGE_INDEX, struct.pack('<H', chunk.channel)
                               + _prefixed(chunk.index)))
            self._chunk_indexes.append(_record(CHUNK_INDEX, struct.pack(
                '<QQQQI', chunk.start, chunk.end, start, index_start - start, 10)
                + struct.pack('<HQ', chunk.channel, index_start)
                + struct.pack('<Q', self._position - index_start) + _string('zstd')
                + struct.pack('<QQ', len(compressed), chunk.size)))

    def time_range(self) -> tuple[int, int]:
        """First and last log time written (0, 0 when none)."""
        return (self._start, self._end) if self._end else (0, 0)

    def abort(self) -> None:
        """Stop the compression threads, leaving the file incomplete."""
        self._pool.shutdown(cancel_futures=True)
        self._pending.clear()

    def finish(self) -> None:
        """Write the pending chunks, data end, summary and footer (not closing the stream)."""
        self.flush()
        self._pool.shutdown()
        self.stream.write(_record(DATA_END, struct.pack('<I', self._crc)))
        summary_start = self._position + 13
        groups = [
            (SCHEMA, [self._schema_record(s) for s in range(1, len(self.schemas) + 1)]),
            (CHANNEL, [self._channel_record(c) for c in range(1, len(self.channels) + 1)]),
            (CHUNK_INDEX, self._chunk_indexes),
            (METADATA_INDEX, [_record(METADATA_INDEX, struct.pack('<QQ', offset, length)
                                      + _string(name))
                              for offset, length, name in self._metadata]),
            (STATISTICS, [self._statistics()]),
        ]
        summary, offsets = b'', b''
        for opcode, records in groups:
            if records:
                group = b''.join(records)
                offsets += _record(SUMMARY_OFFSET, struct.pack(
                    '<BQQ', opcode, summary_start + len(summary), len(group)))
                summary += group
        offset_start = summary_start + len(summary)
        footer = struct.pack('<BQQQ', FOOTER, 20, summary_start, offset_start)
        summary_crc = zlib.crc32(summary + offsets + footer)
        self.stream.write(summary + offsets + footer + struct.pack('<I', summary_crc) + MAGIC)

    def _statistics(self) -> bytes:
        counts = b''.join(struct.pack('<HQ', c, channel.count)
                          for c, channel in enumerate(self.channels, 1))
        total = sum(channel.count for channel in self.channels)
        start, end = self.time_range()
        return _record(STATISTICS, struct.pack(
            '<QHIIIIQQ', total, len(self.schemas), len(self.channels), 0, len(self._metadata),
            len(self._chunk_indexes), start, end) + _prefixed(counts))
