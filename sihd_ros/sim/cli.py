"""``sihd_sim``: write a simulated CRAFT recording as a rosbag2 bag.

The bag writer (rosbags' type store, mcap, zstd) is imported only when a bag
is written, so ``--help`` stays quick.
"""

from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path
import sys
from typing import Optional, Sequence

import numpy as np

from sihd_ros.messages.names import (GROUND_TRUTH, JOINT_STATE, JOINT_STATES, JOINT_TRAJECTORY,
                                     PLATFORM_POSE, POSE_STAMPED)
from sihd_ros.sim.measurement import Measurement
from sihd_ros.sim.recording import JOINT_NAMES, Recording, simulate
from sihd_ros.sim.scenarios import SCENARIOS


def pose_messages(recording: Recording, every: int) -> tuple[np.ndarray, list[bytes]]:
    """Serialise geometry_msgs/PoseStamped for every ``every``-th sample."""
    from sihd_ros.messages.typestore import TYPESTORE
    types = TYPESTORE.types
    pose_type, header_type = types[POSE_STAMPED], types['std_msgs/msg/Header']
    index = np.arange(0, recording.stamps_ns.size, every)
    messages = []
    for k in index:
        x, y, z, roll, pitch, yaw = recording.pose[k]
        cr, sr = np.cos(roll / 2), np.sin(roll / 2)
        cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
        cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
        stamp = int(recording.stamps_ns[k])
        message = pose_type(
            header=header_type(stamp=types['builtin_interfaces/msg/Time'](
                sec=stamp // 10 ** 9, nanosec=stamp % 10 ** 9), frame_id='craft_base'),
            pose=types['geometry_msgs/msg/Pose'](
                position=types['geometry_msgs/msg/Point'](x=x, y=y, z=z),
                orientation=types['geometry_msgs/msg/Quaternion'](
                    x=sr * cp * cy - cr * sp * sy, y=cr * sp * cy + sr * cp * sy,
                    z=cr * cp * sy - sr * sp * cy, w=cr * cp * cy + sr * sp * sy)))
        messages.append(bytes(TYPESTORE.serialize_cdr(message, pose_type.__msgtype__)))
    return recording.stamps_ns[index], messages


def decimation(rate: float, sample_period: float) -> int:
    """Keep every n-th sample to publish at ``rate`` Hz (at least every sample)."""
    return max(1, int(round(1.0 / (rate * sample_period))))


def write_recording(recording: Recording, path: Path, sample_period: float,
                    truth_rate: float, pose_rate: float) -> int:
    """Write the topics of a recording into a new bag at ``path``.

    Ground truth and pose are published on the stamps of every n-th encoder
    sample, n set by their rates.
    """
    from sihd_ros.bags.mcap_writer import Messages
    from sihd_ros.bags.writer import bag_writer, Connection, write_interleaved
    from sihd_ros.messages.cdr import joint_state_layout, joint_trajectory_layout
    reported = () if recording.encoder_velocity is None else (recording.encoder_velocity,)
    n = len(JOINT_NAMES)
    states = joint_state_layout(JOINT_NAMES, (n, n if reported else 0, 0))
    truth = joint_trajectory_layout(JOINT_NAMES)
    kept = slice(None, None, decimation(truth_rate, sample_period))
    with bag_writer(path) as writer:
        streams: list[tuple[Connection, np.ndarray, Messages]] = [
            (writer.add_connection(JOINT_STATES, JOINT_STATE),
             recording.stamps_ns, states.encode(recording.stamps_ns, recording.encoder,
                                                *reported)),
            (writer.add_connection(GROUND_TRUTH, JOINT_TRAJECTORY),
             recording.stamps_ns[kept], truth.encode(
                 recording.stamps_ns[kept], recording.position[kept],
                 recording.velocity[kept], recording.acceleration[kept])),
        ]
        if pose_rate > 0:
            stamps, messages = pose_messages(recording, decimation(pose_rate, sample_period))
            streams.append((writer.add_connection(PLATFORM_POSE, POSE_STAMPED), stamps,
                            messages))
        return write_interleaved(writer, streams)


def parse_args(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    """Parse the command line."""
    defaults = argparse.Namespace(**{f.name: f.default for f in fields(Measurement)})
    parser = argparse.ArgumentParser(
        prog='sihd_sim', description='Simulate a CRAFT recording (encoder angles and '
        'exact ground truth) and write it as a rosbag2 bag (MCAP, zstd).')
    parser.add_argument('--scenario', choices=sorted(SCENARIOS), default='paper')
    parser.add_argument('--seed', type=int, default=7)
    parser.add_argument('--out', type=Path, required=True, help='bag directory to create')
    parser.add_argument('--force', action='store_true', help='replace an existing --out')
    parser.add_argument('--sample-period', type=float, default=defaults.sample_period)
    parser.add_argument('--counts-per-turn', type=int, default=defaults.counts_per_turn,
                        help='encoder counts per motor turn (0: none)')
    parser.add_argument('--noise-std', type=float, default=defaults.noise_std,
                        help='white noise on the motor angle (rad)')
    parser.add_argument('--jitter-std', type=float, default=defaults.jitter_std,
                        help='sample-time jitter (s)')
    parser.add_argument('--drop-rate', type=float, default=defaults.drop_rate)
    parser.add_argument('--outlier-rate', type=float, default=defaults.outlier_rate)
    parser.add_argument('--nan-rate', type=float, default=defaults.nan_rate)
    parser.add_argument('--velocity-std', type=float, default=None,
                        help='fill the JointState velocity field (drive-measured motor '
                        'velocity) with this white noise (rad/s); default: left empty')
    parser.add_argument('--truth-rate', type=float, default=1000.0,
                        help='ground-truth rate (Hz), on encoder stamps')
    parser.add_argument('--pose-rate', type=float, default=100.0,
                        help='platform pose rate (Hz, 0: no pose topic)')
    return parser.parse_args(argv)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``sihd_sim``; returns the exit code."""
    args = parse_args(argv)
    from sihd_ros.reports.output import atomic_output, OutputExistsError
    try:
        if args.pose_rate < 0:
            raise ValueError(f'--pose-rate = {args.pose_rate} must be >= 0')
        if not args.truth_rate > 0:
            raise ValueError(f'--truth-rate = {args.truth_rate} must be > 0')
        measurement = Measurement(
            sample_period=args.sample_period, counts_per_turn=args.counts_per_turn,
            noise_std=args.noise_std, jitter_std=args.jitter_std,
            drop_rate=args.drop_rate, outlier_rate=args.outlier_rate,
            nan_rate=args.nan_rate, velocity_std=args.velocity_std)
        recording = simulate(SCENARIOS[args.scenario](), measurement, args.seed)
        with atomic_output(args.out, args.force) as staging:
            count = write_recording(recording, staging, measurement.sample_period,
                                    args.truth_rate, args.pose_rate)
    except (ValueError, OutputExistsError) as error:
        print(f'sihd_sim: error: {error}', file=sys.stderr)
        return 2
    duration = (recording.stamps_ns[-1] - recording.stamps_ns[0]) / 1e9
    print(f'sihd_sim: wrote {args.out} ({args.scenario}, seed {args.seed}): '
          f'{recording.stamps_ns.size} samples over {duration:.1f} s, {count} messages; '
          f'max cable speed {recording.max_cable_speed:.2f} m/s (limit 5.9)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
