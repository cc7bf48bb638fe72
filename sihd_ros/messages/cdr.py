"""Batch CDR encoding and decoding of fixed-layout JointState / JointTrajectory.

Per-message (de)serialisation in Python costs microseconds a message; at 1 kHz a
ten-minute bag is 600 k messages per topic. When the joint names and frame id
are fixed, every message has the same byte layout, so a whole block is built or
read as one (T, L) byte array with numpy. The tests check every layout against
rosbags' own serialiser.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache
import struct
from typing import Optional, Sequence

import numpy as np

__all__ = ['CDR_LE', 'estimate_layouts', 'joint_state_layout', 'joint_trajectory_layout',
           'Layout', 'RawMessages']

#: CDR little-endian encapsulation header (XCDR1, as rclpy writes it).
CDR_LE = b'\x00\x01\x00\x00'


@dataclass
class _Builder:
    """Appends CDR fields to a template and remembers where the variable parts are."""

    data: bytearray = field(default_factory=bytearray)
    padding: list[int] = field(default_factory=list)

    def align(self, size: int) -> None:
        # Writers need not zero alignment padding (rclpy leaves it as is).
        gap = -len(self.data) % size
        self.padding.extend(range(len(self.data), len(self.data) + gap))
        self.data += b'\x00' * gap

    def u32(self, value: int) -> int:
        self.align(4)
        offset = len(self.data)
        self.data += int(value).to_bytes(4, 'little')
        return offset

    def string(self, text: str) -> None:
        encoded = text.encode()
        self.u32(len(encoded) + 1)
        self.data += encoded + b'\x00'

    def strings(self, texts: Sequence[str]) -> None:
        self.u32(len(texts))
        for text in texts:
            self.string(text)

    def doubles(self, count: int) -> int:
        """Append a sequence<double> of ``count`` zeros; return its first byte."""
        self.u32(count)
        if count:
            self.align(8)
        offset = len(self.data)
        self.data += b'\x00' * (8 * count)
        return offset

    def header(self, frame_id: str) -> int:
        offset = self.u32(0)  # stamp.sec, then stamp.nanosec
        self.u32(0)
        self.string(frame_id)
        return offset


@dataclass(frozen=True)
class RawMessages:
    """Serialised messages held in one buffer, without a bytes object each.

    Attributes:
        buffer: (N,) uint8 bytes holding every message.
        starts: (T,) offset of each message in ``buffer``.
        lengths: (T,) length of each message.
    """

    buffer: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray

    @classmethod
    def join(cls, raws: Sequence[bytes]) -> RawMessages:
        """Hold a sequence of byte strings."""
        lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
        starts = np.zeros(len(raws), dtype=np.int64)
        np.cumsum(lengths[:-1], out=starts[1:])
        return cls(np.frombuffer(b''.join(raws), dtype=np.uint8), starts, lengths)

    def __len__(self) -> int:
        return self.starts.size

    def __getitem__(self, k: int) -> bytes:
        start = int(self.starts[k])
        return self.buffer[start:start + int(self.lengths[k])].tobytes()

    def take(self, indices: np.ndarray) -> RawMessages:
        """Return the messages at ``indices`` (same buffer)."""
        return RawMessages(self.buffer, self.starts[indices], self.lengths[indices])

    def heads(self, size: int) -> np.ndarray:
        """(T, size) array of the first ``size`` bytes of each message (all that long)."""
        count = self.starts.size
        if count == 0:
            return np.zeros((0, size), dtype=np.uint8)
        first = int(self.starts[0])
        stride = int(self.starts[1] - first) if count > 1 else size
        if (stride >= size and first + stride * (count - 1) + size <= self.buffer.size
                and (np.diff(self.starts) == stride).all()):
            # Evenly spaced (consecutive records of one topic): a strided view.
            return np.lib.stride_tricks.as_strided(
                self.buffer[first:], (count, size), (stride, 1), writeable=False).copy()
        return self.buffer[self.starts[:, None] + np.arange(size)]


@dataclass(frozen=True)
class Layout:
    """Byte layout of one fixed-shape message type.

    Attributes:
        template: The whole serialised message (with the CDR header) with
            zero stamps and values.
        stamp: Offset of ``header.stamp.sec`` in the message bytes.
        arrays: Offset and length of each non-empty double array, in field order.
        padding: Offsets of alignment padding bytes (any value on input).
    """

    template: np.ndarray
    stamp: int
    arrays: tuple[tuple[int, int], ...]
    padding: tuple[int, ...] = ()

    @cached_property
    def _template_bytes(self) -> bytes:
        return self.template.tobytes()

    @property
    def size(self) -> int:
        """Length of one message in bytes."""
        return self.template.size

    @cached_property
    def constant_mask(self) -> np.ndarray:
        """Boolean mask of the bytes that are the same in every message."""
        mask = np.ones(self.size, dtype=bool)
        mask[list(self.padding)] = False
        mask[self.stamp:self.stamp + 8] = False
        for offset, count in self.arrays:
            mask[offset:offset + 8 * count] = False
        return mask

    @cached_property
    def _constant_runs(self) -> tuple[tuple[int, int, bytes], ...]:
        edges = np.flatnonzero(np.diff(np.r_[0, self.constant_mask.astype(np.int8), 0]))
        return tuple((int(a), int(b), self._template_bytes[a:b])
                     for a, b in zip(edges[::2], edges[1::2]))

    def matches(self, raw: bytes) -> bool:
        """Whether one serialised message has this layout.

        The counts and strings fix where a message ends: bytes past the layout
        are padding (rclpy and some RMWs append a few), so longer ones match.
        """
        return len(raw) >= self.size and all(
            raw[a:b] == part for a, b, part in self._constant_runs)

    def match_block(self, raws: RawMessages) -> tuple[np.ndarray, np.ndarray]:
        """Find the messages of this layout among ``raws``.

        Returns:
            A bool per message, and the (matched, size) uint8 array of those messages.
        """
        candidates = np.flatnonzero(raws.lengths >= self.size)
        block = raws.take(candidates).heads(self.size)
        mask = self.constant_mask
        same = (block[:, mask] == self.template[mask]).all(axis=1)
        matched = np.zeros(len(raws), dtype=bool)
        matched[candidates[same]] = True
        return matched, block[same]

    def encode(self, stamps_ns: np.ndarray, *arrays: np.ndarray,
               out: Optional[np.ndarray] = None) -> np.ndarray:
        """Build T messages: returns a (T, size) uint8 array, one message a row.

        Args:
            stamps_ns: (T,) header stamps in integer nanoseconds.
            *arrays: One (T, count) float array per double array of the layout.
            out: (T, size) uint8 array to build them in (rows may be apart, as
                in :class:`~sihd_ros.bags.mcap_writer.MessageBlock`).
        """
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        if out is None:
            out = np.empty((stamps.size, self.size), dtype=np.uint8)
        out[:] = self.template
        stamp = np.empty((stamps.size, 2), dtype='<u4')
        stamp[:, 0] = (stamps // 1_000_000_000).astype('<i4').view('<u4')
        stamp[:, 1] = stamps % 1_000_000_000
        out[:, self.stamp:self.stamp + 8] = stamp.view(np.uint8)
        for (offset, count), values in zip(self.arrays, arrays):
            block = np.ascontiguousarray(values, dtype='<f8').reshape(stamps.size, count)
            out[:, offset:offset + 8 * count] = block.view(np.uint8)
        return out

    def encode_one(self, stamp_ns: int, *arrays: np.ndarray) -> bytes:
        """Build one message (the node's per-sample path)."""
        data = bytearray(self._template_bytes)
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        struct.pack_into('<iI', data, self.stamp, sec, nanosec)
        for (offset, count), values in zip(self.arrays, arrays):
            data[offset:offset + 8 * count] = np.asarray(values, dtype='<f8').tobytes()
        return bytes(data)

    def decode(self, messages: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """Read stamps and arrays back from a (T, size) uint8 array of messages."""
        stamp = np.ascontiguousarray(messages[:, self.stamp:self.stamp + 8]).view('<u4')
        stamps = (stamp[:, 0].view('<i4').astype(np.int64) * 1_000_000_000
                  + stamp[:, 1].astype(np.int64))
        arrays = [np.ascontiguousarray(messages[:, o:o + 8 * n]).view('<f8')
                  for o, n in self.arrays]
        return stamps, arrays


def joint_state_layout(names: Sequence[str], lengths: Optional[Sequence[int]] = None,
                       frame_id: str = '') -> Layout:
    """Layout of a sensor_msgs/JointState.

    Args:
        names: Joint names.
        lengths: Lengths of position, velocity and effort; default
            ``(len(names), 0, 0)``.
        frame_id: Header frame id.
    """
    body = _Builder()
    stamp = body.header(frame_id)
    body.strings(names)
    counts = (len(names), 0, 0) if lengths is None else tuple(lengths)
    arrays = tuple((body.doubles(n), n) for n in counts)
    data = CDR_LE + bytes(body.data)
    return Layout(np.frombuffer(data, dtype=np.uint8), stamp + 4,
                  tuple((o + 4, c) for o, c in arrays if c),
                  tuple(o + 4 for o in body.padding))


def joint_trajectory_layout(names: Sequence[str], frame_id: str = '') -> Layout:
    """Layout of a trajectory_msgs/JointTrajectory holding one point.

    The point carries positions, velocities and accelerations (no effort) and
    ``time_from_start`` 0, as the node and the simulator publish it.
    """
    body = _Builder()
    stamp = body.header(frame_id)
    body.strings(names)
    body.u32(1)
    n = len(names)
    arrays = tuple((body.doubles(n), n) for _ in range(3))
    body.doubles(0)  # effort
    body.u32(0)  # time_from_start.sec
    body.u32(0)  # time_from_start.nanosec
    data = CDR_LE + bytes(body.data)
    return Layout(np.frombuffer(data, dtype=np.uint8), stamp + 4,
                  tuple((o + 4, c) for o, c in arrays), tuple(o + 4 for o in body.padding))


@lru_cache(maxsize=64)
def estimate_layouts(names: tuple[str, ...], frame_id: str = '') -> tuple[Layout, Layout]:
    """Layouts of the node's two outputs for these joints.

    Returns:
        ``~/joint_states`` (JointState with position and velocity) and
        ``~/joint_estimates`` (JointTrajectory with one point).
    """
    return (joint_state_layout(names, (len(names), len(names), 0), frame_id),
            joint_trajectory_layout(names, frame_id))
