"""Writing rosbag2 bags (MCAP with zstd chunks, Jazzy metadata v9).

Into a staging path of :func:`~sihd_ros.reports.output.atomic_output`, so that a
failure leaves no bag that looks complete.

The MCAP file comes from :class:`~sihd_ros.bags.mcap_writer.McapWriter`
(blocks of messages at once); the schemas are the ros2msg definitions that
rosbags' type store generates, and ``metadata.yaml`` is what ``ros2 bag``
on Jazzy writes.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Optional, Sequence

import numpy as np
from rosbags.typesys.store import Typestore

from sihd_ros.bags.mcap_writer import McapWriter, MessageBlock, Messages
from sihd_ros.messages.typestore import TYPESTORE
import yaml

__all__ = ['bag_writer', 'BagWriter', 'Connection', 'write_interleaved']


@dataclass(frozen=True)
class Connection:
    """A topic of the bag being written."""

    id: int  # noqa: A003 - rosbags' Connection calls it id too
    topic: str
    msgtype: str
    digest: str


@dataclass
class BagWriter:
    """A rosbag2 bag directory as ``ros2 bag record`` on Jazzy writes it.

    One MCAP file ``<name>.mcap`` (profile ros2, zstd chunks, CDR messages)
    and ``metadata.yaml`` version 9, written by :meth:`close`.

    Args:
        path: Bag directory to create (it must not exist).
        threads: Compression threads.
    """

    path: Path
    threads: int = 2
    connections: list[Connection] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        self.path.mkdir(parents=True)
        self._file = (self.path / f'{self.path.name}.mcap').open('xb')
        self.mcap = McapWriter(self._file, library='sihd_ros', threads=self.threads)
        self._schemas: dict[str, int] = {}

    def add_connection(self, topic: str, msgtype: str, typestore: Typestore = TYPESTORE
                       ) -> Connection:
        """Add a topic of ``msgtype`` (schema from ``typestore``, ros2msg text)."""
        if msgtype not in self._schemas:
            text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
            encoding = 'ros2idl' if text.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
            self._schemas[msgtype] = self.mcap.add_schema(msgtype, encoding, text.encode())
        channel = self.mcap.add_channel(topic, self._schemas[msgtype], 'cdr',
                                        {'offered_qos_profiles': '[]'})
        connection = Connection(channel, topic, msgtype, typestore.hash_rihs01(msgtype))
        self.connections.append(connection)
        return connection

    def write(self, connection: Connection, log_times: np.ndarray, messages: Messages) -> None:
        """Write messages of one topic, in the order given (see :func:`write_interleaved`)."""
        self.mcap.write(connection.id, log_times, messages)

    def metadata(self) -> dict[str, Any]:
        """Return the ``rosbag2_bagfile_information`` of ``metadata.yaml`` (version 9)."""
        counts = {c.id: self.mcap.channels[c.id - 1].count for c in self.connections}
        total = sum(counts.values())
        start, end = self.mcap.time_range()
        name = f'{self.path.name}.mcap'
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'relative_file_paths': [name],
            'duration': {'nanoseconds': end - start},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': [
                {'topic_metadata': {'name': c.topic, 'type': c.msgtype,
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': [],
                                    'type_description_hash': c.digest},
                 'message_count': counts[c.id]} for c in self.connections],
            'compression_format': '',
            'compression_mode': '',
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': end - start}, 'message_count': total}],
            'custom_data': None,
            'ros_distro': 'jazzy',
        }

    def close(self) -> None:
        """Finish the MCAP file and write ``metadata.yaml``."""
        info = self.metadata()
        self.mcap.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
            info, sort_keys=False).strip()})
        self.mcap.finish()
        self._file.close()
        (self.path / 'metadata.yaml').write_text(yaml.safe_dump(
            {'rosbag2_bagfile_information': info}, sort_keys=False))

    def abort(self) -> None:
        """Stop without a summary (the caller discards the directory)."""
        self.mcap.abort()
        self._file.close()


@contextmanager
def bag_writer(path: Path, threads: int = 2) -> Iterator[BagWriter]:
    """Open a rosbag2 writer as ``ros2 bag`` on Jazzy writes: MCAP, version 9, zstd."""
    writer = BagWriter(Path(path), threads)
    try:
        yield writer
    except BaseException:
        writer.abort()
        raise
    writer.close()


def write_interleaved(writer: BagWriter,
                      streams: Sequence[tuple[Connection, np.ndarray, Messages]],
                      progress: Optional[Callable[[int], None]] = None) -> int:
    """Write several topics' messages, each topic in log-time order.

    Each topic goes into chunks of its own; readers order messages by log time
    across chunks (MCAP's chunk and message indexes), as rosbags and the mcap
    library do. Several streams of one topic (messages of different sizes) are
    merged into one.

    Args:
        writer: An open writer.
        streams: ``(connection, log_times_ns, messages)``, where ``messages``
            is a :class:`~sihd_ros.bags.mcap_writer.MessageBlock`, a (T, L)
            uint8 array or a sequence of bytes.
        progress: Called with the number of messages written, per topic.

    Returns:
        The number of messages written.
    """
    by_topic: dict[int, list[tuple[Connection, np.ndarray, Messages]]] = {}
    for connection, times, messages in streams:
        by_topic.setdefault(connection.id, []).append((connection, times, messages))
    total = 0
    for parts in by_topic.values():
        connection, times, messages = parts[0]
        if len(parts) > 1:
            times = np.concatenate([p[1] for p in parts])
            messages = [m for p in parts for m in _as_bytes(p[2])]
        times = np.asarray(times, dtype=np.int64)
        if times.size > 1 and (np.diff(times) < 0).any():
            order = np.argsort(times, kind='stable')
            times = times[order]
            messages = (messages[order] if isinstance(messages, (np.ndarray, MessageBlock))
                        else [messages[k] for k in order])
        writer.write(connection, times, messages)
        total += times.size
        if progress is not None:
            progress(times.size)
    return total


def _as_bytes(messages: Messages) -> Sequence[bytes]:
    """Messages as one bytes object each."""
    if isinstance(messages, MessageBlock):
        messages = messages.messages
    if not isinstance(messages, np.ndarray):
        return messages
    size = messages.shape[1]
    blob = np.ascontiguousarray(messages).tobytes()
    return [blob[k:k + size] for k in range(0, len(blob), size)]
