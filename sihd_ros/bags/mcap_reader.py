"""Reading chosen topics of indexed MCAP files a chunk at a time.

rosbags reads every bag kind, one message (and one Python object) at a time.
MCAP files with a summary and message indexes (``ros2 bag record`` and this
package write them) can be read a whole chunk at once: the mcap library's
reader gives the summary (channels, chunk indexes), each chunk of a wanted
topic is decompressed in one call, and its message index gives every message's
position, so the messages are found with numpy.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
import struct
from typing import Iterator, Sequence
import zlib

from mcap.reader import make_reader
import numpy as np

from sihd_ros.bags.mcap_writer import CHUNK, MESSAGE, MESSAGE_HEADER, MESSAGE_INDEX
from sihd_ros.messages.cdr import RawMessages
import zstandard

__all__ = ['IndexUnusable', 'read_indexed']


class IndexUnusable(Exception):
    """The file cannot be read from its indexes; read it message by message instead."""


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == 'zstd':
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == '':
        return data
    raise IndexUnusable(f'chunk compression {compression!r}: left to rosbags')


def _chunk_records(data: bytes) -> np.ndarray:
    """Return the uncompressed records of a Chunk record (checked against its CRC)."""
    opcode, _, _, _, size, crc, name_length = struct.unpack_from('<BQQQQII', data)
    if opcode != CHUNK:
        raise IndexUnusable('chunk index points at no chunk')
    compression = data[41:41 + name_length].decode()
    records_length, = struct.unpack_from('<Q', data, 41 + name_length)
    start = 49 + name_length
    try:
        records = _decompress(compression, data[start:start + records_length], size)
    except Exception as error:  # noqa: B902 - each codec raises its own types
        raise IndexUnusable(f'chunk does not decompress: {error}') from None
    if len(records) != size or (crc and zlib.crc32(records) != crc):
        raise IndexUnusable('chunk size or CRC does not match')
    return np.frombuffer(records, dtype=np.uint8)


def _messages(records: np.ndarray, index: bytes, channel: int
              ) -> tuple[RawMessages, np.ndarray]:
    """Messages of one channel in a chunk, from its Message Index record."""
    opcode, _, indexed, size = struct.unpack_from('<BQHI', index)
    if opcode != MESSAGE_INDEX or indexed != channel:
        raise IndexUnusable('chunk index points at no message index')
    entries = np.frombuffer(index, dtype='<u8', count=size // 8, offset=15).reshape(-1, 2)
    offsets = entries[:, 1].astype(np.int64)
    if offsets.size and (offsets.max() + MESSAGE_HEADER > records.size):
        raise IndexUnusable('message index points past its chunk')
    heads = records[offsets[:, None] + np.arange(11)]
    lengths = np.ascontiguousarray(heads[:, 1:9]).view('<u8')[:, 0].astype(np.int64)
    channels = np.ascontiguousarray(heads[:, 9:11]).view('<u2')[:, 0]
    if ((heads[:, 0] != MESSAGE).any() or (channels != channel).any()
            or (offsets + 9 + lengths > records.size).any()):
        raise IndexUnusable('message index entries are not messages of the channel')
    raws = RawMessages(records, offsets + MESSAGE_HEADER, lengths - (MESSAGE_HEADER - 9))
    return raws, entries[:, 0].astype(np.int64)


def read_indexed(files: Sequence[Path], topics: Sequence[str], expected: dict[str, int]
                 ) -> Iterator[tuple[str, RawMessages, np.ndarray]]:
    """Yield (topic, messages, log times) a chunk at a time, in file order.

    Messages are in chunk order, not merged by log time: the caller sorts.

    Args:
        files: MCAP files of one bag.
        topics: Topics wanted (CDR-encoded).
        expected: Message count of each topic (the bag's metadata): checked at the end.

    Raises:
        IndexUnusable: No summary, chunk or message indexes, or they do not
            account for every message (raised before the first message when it can be).
    """
    seen: Counter[str] = Counter()
    for file in files:
        with open(file, 'rb') as stream:
            try:
                summary = make_reader(stream).get_summary()
            except Exception as error:  # noqa: B902 - the mcap library raises many types
                raise IndexUnusable(f'no summary: {error}') from None
            if summary is None or not summary.chunk_indexes:
                raise IndexUnusable('no chunk index')
            wanted = {cid: c.topic for cid, c in summary.channels.items() if c.topic in topics}
            if any(summary.channels[c].message_encoding != 'cdr' for c in wanted):
                raise IndexUnusable('messages are not CDR')
            for chunk in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                channels = [c for c in chunk.message_index_offsets if c in wanted]
                if not channels:
                    continue
                stream.seek(chunk.chunk_start_offset)
                data = stream.read(chunk.chunk_length + chunk.message_index_length)
                records = _chunk_records(data)
                for channel in channels:
                    start = chunk.message_index_offsets[channel] - chunk.chunk_start_offset
                    raws, log_times = _messages(records, data[start:], channel)
                    seen[wanted[channel]] += len(raws)
                    yield wanted[channel], raws, log_times
    if any(seen[topic] != count for topic, count in expected.items()):
        raise IndexUnusable('the indexes do not account for every message')
