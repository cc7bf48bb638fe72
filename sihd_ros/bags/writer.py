"""Writing rosbag2 bags (MCAP, Jazzy metadata v9, zstd chunks) atomically."""

from __future__ import annotations

from collections import defaultdict
from contextlib import contextmanager
from io import BytesIO
from pathlib import Path
import shutil
import tempfile
from typing import Callable, Iterator, Optional, Sequence

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import get_typestore, Stores

#: The one type store of the package: ROS 2 Jazzy.
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


class OutputExistsError(FileExistsError):
    """The output path exists and overwriting was not asked for."""


@contextmanager
def atomic_output(path: Path, force: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``, renamed to it only on success.

    Nothing that looks complete is left behind on failure: the temporary
    directory is removed, and an existing ``path`` is replaced only at the end.

    Raises:
        OutputExistsError: ``path`` exists and ``force`` is false.
    """
    path = Path(path)
    if path.exists() and not force:
        raise OutputExistsError(f'{path} exists; pass --force to overwrite it')
    path.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f'.{path.name}.', suffix='.partial',
                                    dir=path.parent))
    try:
        yield staging / path.name
        if path.exists():
            shutil.rmtree(path) if path.is_dir() else path.unlink()
        (staging / path.name).rename(path)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextmanager
def bag_writer(path: Path) -> Iterator[Writer]:
    """Open a rosbag2 writer as ``ros2 bag`` on Jazzy writes: MCAP, version 9, zstd."""
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    try:
        yield writer
    finally:
        writer.close()


def write_interleaved(writer: Writer, streams: Sequence[tuple[object, np.ndarray, Sequence]],
                      progress: Optional[Callable[[int], None]] = None) -> int:
    """Write several topics' messages.

    Fixed-size blocks ((T, L) uint8 arrays) go to the MCAP storage in batches,
    one chunk per piece of a topic; readers order messages by log time across
    and within chunks (MCAP's message indexes), as rosbags and the mcap library
    do. Sequences of bytes, and any storage the batch path does not know, are
    written message by message in log-time order.

    Args:
        writer: An open writer.
        streams: ``(connection, log_times_ns, messages)`` per topic, where
            ``messages`` is a (T, L) uint8 array or a sequence of bytes.
        progress: Called with the number of messages written.

    Returns:
        The number of messages written.
    """
    batch = _McapBatch.attach(writer)
    singles = []
    total = 0
    for connection, times, messages in streams:
        times = np.asarray(times, dtype=np.int64)
        if batch is not None and isinstance(messages, np.ndarray):
            batch.append(connection, times, messages)
            if progress is not None:
                progress(times.size)
        else:
            singles.append((connection, times, messages))
        total += times.size
    if singles:
        _write_one_by_one(writer, singles, progress)
    return total


def _write_one_by_one(writer: Writer, streams, progress) -> None:
    times = np.concatenate([s[1] for s in streams])
    owner = np.concatenate([np.full(len(s[1]), i) for i, s in enumerate(streams)])
    index = np.concatenate([np.arange(len(s[1])) for s in streams])
    order = np.argsort(times, kind='stable')
    connections = [s[0] for s in streams]
    payloads = [_Rows(s[2]) if isinstance(s[2], np.ndarray) else s[2] for s in streams]
    for time, stream, k in zip(times[order].tolist(), owner[order].tolist(),
                               index[order].tolist()):
        writer.write(connections[stream], time, payloads[stream][k])
    if progress is not None:
        progress(order.size)


class _Rows:
    """Rows of a (T, L) byte array as bytes, sliced from one buffer."""

    def __init__(self, rows: np.ndarray) -> None:
        self._blob = np.ascontiguousarray(rows, dtype=np.uint8).tobytes()
        self._size = rows.shape[1]

    def __getitem__(self, k: int) -> bytes:
        return self._blob[k * self._size:(k + 1) * self._size]


class _McapBatch:
    """Appends blocks of equal-size messages to rosbags' MCAP writer, chunk by chunk.

    This reaches into the storage writer of the pinned rosbags version (its
    pending chunk, chunk index and counters) and writes the same records that
    its per-message ``write`` and ``close_chunk`` would; :meth:`attach` falls
    back to per-message writes when those internals are not there.
    """

    CHUNK_BYTES = 2 ** 20

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.storage = writer.storage

    @classmethod
    def attach(cls, writer: Writer) -> Optional[_McapBatch]:
        storage = getattr(writer, 'storage', None)
        needed = ('chunk', 'bio', 'chunks', 'compressor', 'compression', 'channel_stats',
                  'message_start_time', 'message_end_time')
        if (not isinstance(getattr(writer, 'counts', None), dict)
                or not all(hasattr(storage, name) for name in needed)
                or not hasattr(storage.chunk, 'msgs')):
            return None
        return cls(writer)

    def append(self, connection, times: np.ndarray, messages: np.ndarray) -> None:
        """Write (T, L) messages with their log times as message records."""
        count, size = messages.shape
        if count == 0:
            return
        if self.storage.chunk.bio.tell():
            self.close_chunk()
        records = np.empty((count, 31 + size), dtype=np.uint8)
        records[:, 0] = 0x05  # MCAP Message record
        records[:, 1:9] = np.frombuffer((22 + size).to_bytes(8, 'little'), dtype=np.uint8)
        records[:, 9:11] = np.frombuffer(connection.id.to_bytes(2, 'little'), dtype=np.uint8)
        records[:, 11:15] = 0  # sequence
        stamp = np.ascontiguousarray(times, dtype='<u8').view(np.uint8).reshape(count, 8)
        records[:, 15:23] = stamp  # log time
        records[:, 23:31] = stamp  # publish time
        records[:, 31:] = messages
        per_chunk = max(1, self.CHUNK_BYTES // records.shape[1])
        for start in range(0, count, per_chunk):
            self._fill_chunk(connection.id, times[start:start + per_chunk],
                             records[start:start + per_chunk])
        low, high = int(times.min()), int(times.max())
        self.storage.channel_stats[connection.id] += count
        self.storage.message_start_time = min(low, self.storage.message_start_time)
        self.storage.message_end_time = max(high, self.storage.message_end_time)
        self.writer.counts[connection.id] += count
        self.writer.min_timestamp = min(low, self.writer.min_timestamp)
        self.writer.max_timestamp = max(high, self.writer.max_timestamp)

    def _fill_chunk(self, channel: int, times: np.ndarray, records: np.ndarray) -> None:
        chunk = self.storage.chunk
        offsets = np.arange(records.shape[0], dtype=np.uint64) * np.uint64(records.shape[1])
        chunk.msgs[channel] = np.column_stack([times.astype(np.uint64), offsets])
        chunk.bio.write(records.tobytes())
        chunk.message_start_time = min(int(times.min()), chunk.message_start_time)
        chunk.message_end_time = max(int(times.max()), chunk.message_end_time)
        self.close_chunk()

    def close_chunk(self) -> None:
        """Write the pending chunk, its message indexes and its chunk index entry."""
        storage = self.storage
        chunk = storage.chunk
        data = chunk.bio.getvalue()
        compressed = storage.compressor(data)
        compression = storage.compression.encode()
        body = b''.join([
            _u64(chunk.message_start_time), _u64(chunk.message_end_time), _u64(len(data)),
            _u32(0), _u32(len(compression)), compression, _u64(len(compressed)), compressed])
        chunk_start = storage.bio.tell()
        storage.bio.write(b'\x06' + _u64(len(body)) + body)
        chunk_end = storage.bio.tell()
        index_offsets = []
        for channel, entries in chunk.msgs.items():
            index_offsets.append(_u16(channel) + _u64(storage.bio.tell()))
            pairs = np.asarray(entries, dtype='<u8').reshape(-1, 2).tobytes()
            record = _u16(channel) + _u32(len(pairs)) + pairs
            storage.bio.write(b'\x07' + _u64(len(record)) + record)
        entry = BytesIO()
        entry.write(b''.join([
            _u64(chunk.message_start_time), _u64(chunk.message_end_time), _u64(chunk_start),
            _u64(chunk_end - chunk_start), _u32(10 * len(index_offsets)), *index_offsets,
            _u64(storage.bio.tell() - chunk_end), _u32(len(compression)), compression,
            _u64(len(compressed)), _u64(len(data))]))
        storage.chunks.append(entry)
        storage.chunk = type(chunk)(2 ** 63 - 1, 0, BytesIO(), defaultdict(list))


def _u16(value: int) -> bytes:
    return int(value).to_bytes(2, 'little')


def _u32(value: int) -> bytes:
    return int(value).to_bytes(4, 'little')


def _u64(value: int) -> bytes:
    return int(value).to_bytes(8, 'little')
