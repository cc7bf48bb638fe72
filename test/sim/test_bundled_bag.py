"""bags/craft_sim, remade by the command in bags/README.md, equals the bundled bag on any CPU.

A float64 result depends on the CPU that computed it: numpy, OpenBLAS and glibc's libm
choose their kernels by CPU feature (FMA, AVX2, AVX-512), and these round differently. The
bundled bag's ground truth remade on an AMD EPYC (FMA, no AVX-512) differs from it in
18 765 of 432 024 values, by at most 46 units in the last place of the field's largest
value (6e-15 of it). So everything but the floats is compared exactly (topics, types,
message counts, log times, header stamps, joint names, frame ids, array lengths), and a
float field agrees when no value is further from the bundled one than
:data:`FLOAT_TOLERANCE` times the field's largest magnitude in the bundled bag: over a
thousand times the rounding seen across CPUs, and still failed by a change of one model
parameter by a billionth (:func:`test_a_perturbed_simulator_fails_the_comparison`).

``make test`` runs these tests a second time as on another CPU (``tools/other_cpu.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from sihd_ros.messages.cdr import joint_state_layout, joint_trajectory_layout, RawMessages
from sihd_ros.messages.names import GROUND_TRUTH, JOINT_STATES
from sihd_ros.messages.typestore import TYPESTORE
from sihd_ros.sim import cli
from sihd_ros.sim.model import Craft
from sihd_ros.sim.recording import JOINT_NAMES, simulate

pytestmark = pytest.mark.cpu_sensitive

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = ROOT / 'bags' / 'craft_sim'
#: Largest |fresh − bundled| of a float field, as a share of the field's largest |value|.
FLOAT_TOLERANCE = 1e-11
#: The fixed layouts the simulator writes (names, frame id and lengths are their constant
#: bytes, matched exactly).
LAYOUTS = {JOINT_STATES: joint_state_layout(JOINT_NAMES),
           GROUND_TRUTH: joint_trajectory_layout(JOINT_NAMES)}


@dataclass
class Topic:
    """One topic of a bag: its exact parts, and its float fields by name."""

    msgtype: str
    log_times: np.ndarray
    stamps: np.ndarray
    frame_ids: set
    floats: dict


def read_topics(bag: Path) -> dict[str, Topic]:
    """Read every topic of a simulated bag (fixed layouts in bulk, the pose by rosbags)."""
    raws: dict[str, list] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, log_time, raw in reader.messages():
            raws.setdefault(connection.topic, []).append((log_time, bytes(raw)))
        topics = {}
        for topic, messages in raws.items():
            log_times = np.array([t for t, _ in messages], dtype=np.int64)
            if topic in LAYOUTS:
                layout = LAYOUTS[topic]
                matched, block = layout.match_block(RawMessages.join([r for _, r in messages]))
                assert matched.all(), f'{bag}: {topic}: {np.sum(~matched)} messages differ ' \
                    "in names, frame id or lengths from the simulator's layout"
                stamps, arrays = layout.decode(block)
                floats = dict(zip(('position', 'velocity', 'acceleration'), arrays))
                topics[topic] = Topic(types[topic], log_times, stamps, {''}, floats)
            else:
                decoded = [reader.deserialize(r, types[topic]) for _, r in messages]
                topics[topic] = pose_topic(types[topic], log_times, decoded)
    return topics


def pose_topic(msgtype: str, log_times: np.ndarray, messages: list) -> Topic:
    """Split geometry_msgs/PoseStamped messages into their parts."""
    assert msgtype == 'geometry_msgs/msg/PoseStamped'
    stamps = np.array([m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec
                       for m in messages], dtype=np.int64)
    position = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                         for m in messages])
    orientation = np.array([[m.pose.orientation.x, m.pose.orientation.y,
                             m.pose.orientation.z, m.pose.orientation.w] for m in messages])
    return Topic(msgtype, log_times, stamps, {m.header.frame_id for m in messages},
                 {'position': position, 'orientation': orientation})


def differences(fresh: dict[str, Topic], bundled: dict[str, Topic]) -> list[str]:
    """List what differs: an exact part, or a float field beyond :data:`FLOAT_TOLERANCE`."""
    if fresh.keys() != bundled.keys():
        return [f'topics {sorted(fresh)} != {sorted(bundled)}']
    found = []
    for topic, want in bundled.items():
        got = fresh[topic]
        exact = [part for part in ('msgtype', 'log_times', 'stamps', 'frame_ids')
                 if not np.array_equal(getattr(got, part), getattr(want, part))]
        if exact or got.floats.keys() != want.floats.keys():
            found.append(f'{topic}: {", ".join(exact) or "fields"} differ')
            continue
        for field, values in want.floats.items():
            if got.floats[field].shape != values.shape:
                found.append(f'{topic}.{field}: shape {got.floats[field].shape} != '
                             f'{values.shape}')
                continue
            limit = FLOAT_TOLERANCE * np.max(np.abs(values))
            largest = np.max(np.abs(got.floats[field] - values))
            if not largest <= limit:  # NaN fails too
                found.append(f'{topic}.{field}: |difference| up to {largest:.3g} > {limit:.3g}')
    return found


@pytest.fixture(scope='module')
def bundled() -> dict[str, Topic]:
    return read_topics(BUNDLED)


def remake(out: Path) -> Path:
    """Run the command of bags/README.md, writing to ``out``."""
    readme = (ROOT / 'bags' / 'README.md').read_text()
    command = next(line for line in readme.split('`') if line.startswith('.venv/bin/sihd_sim'))
    arguments = command.split()[1:]
    arguments[arguments.index('--out') + 1] = str(out)
    assert cli.main(arguments) == 0
    return out


def test_bundled_bag_is_regenerated(tmp_path, bundled) -> None:
    fresh = read_topics(remake(tmp_path / 'craft_sim'))
    assert differences(fresh, bundled) == []
    assert len(fresh[JOINT_STATES].stamps) == 90001
    assert sum(p.stat().st_size for p in BUNDLED.iterdir()) <= 10 * 2 ** 20


def test_a_perturbed_simulator_fails_the_comparison(tmp_path, bundled, monkeypatch) -> None:
    """A drum radius larger by one part in 10⁹ moves the truth beyond the tolerance."""
    craft = Craft(drum_radius=Craft().drum_radius * (1 + 1e-9))
    monkeypatch.setattr(cli, 'simulate', functools.partial(simulate, craft=craft))
    found = differences(read_topics(remake(tmp_path / 'perturbed')), bundled)
    where = {f.split(':')[0] for f in found}
    # The encoders round to counts: only the few angles near a count boundary change.
    assert where - {f'{JOINT_STATES}.position'} == {
        f'{GROUND_TRUTH}.{field}' for field in ('position', 'velocity', 'acceleration')}
