"""Writing rosbag2 bags (MCAP, Jazzy metadata v9, zstd chunks) atomically."""

from __future__ import annotations

from contextlib import contextmanager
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
    """Write several topics' messages in log-time order.

    Args:
        writer: An open writer.
        streams: ``(connection, log_times_ns, messages)`` per topic, where
            ``messages`` is a (T, L) uint8 array or a sequence of bytes.
        progress: Called with the number of messages written, every 10 000.

    Returns:
        The number of messages written.
    """
    times = np.concatenate([np.asarray(s[1], dtype=np.int64) for s in streams])
    owner = np.concatenate([np.full(len(s[1]), i) for i, s in enumerate(streams)])
    index = np.concatenate([np.arange(len(s[1])) for s in streams])
    order = np.argsort(times, kind='stable')
    connections = [s[0] for s in streams]
    payloads = [_Rows(s[2]) if isinstance(s[2], np.ndarray) else s[2] for s in streams]
    for count, (time, stream, k) in enumerate(zip(
            times[order].tolist(), owner[order].tolist(), index[order].tolist())):
        writer.write(connections[stream], time, payloads[stream][k])
        if progress is not None and count % 10_000 == 9_999:
            progress(10_000)
    if progress is not None:
        progress(order.size % 10_000)
    return int(order.size)


class _Rows:
    """Rows of a (T, L) byte array as bytes, sliced from one buffer."""

    def __init__(self, rows: np.ndarray) -> None:
        self._blob = np.ascontiguousarray(rows, dtype=np.uint8).tobytes()
        self._size = rows.shape[1]

    def __getitem__(self, k: int) -> bytes:
        return self._blob[k * self._size:(k + 1) * self._size]
