"""
The student's training and evaluation data: headset bags read into memory.

A dataset folder of ``simxr dataset generate`` (``manifest.json`` + ``bags/<name>/``) or any
set of bags with the headset topics is read once into ``HeadsetSequence`` objects: per
control frame, the rig's views after the ingestion node's preprocessing (the same
``simxr_sensors`` ``Preprocessor``, so training sees what the live graph sees), the
headset pose, and the ground truth of ``/reference_pose`` when the bag has it. Nothing is
rendered in training: the bags are the renderings, made once.

Views are kept as uint8 at the student network's input size (``view_size``), which is
what makes an hour of four-view footage fit in memory (4 x 60 x 80 bytes a frame: 69 MB
for 3,600 frames).
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
from typing import Callable, Optional, Sequence

import cv2
import numpy as np

from simxr_policy.core.student.inputs import headset_track, HeadsetTrack
from simxr_policy.errors import PolicyInputError
from simxr_sensors.core.bag.source import BagSource
from simxr_sensors.core.preprocess import rig_preprocessors
from simxr_sensors.core.rig import Rig
from simxr_sensors.core.rig_file import find_rig, rig_from_dict
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.rotations import quat_to_mat

POSE_TOPIC = '/headset/pose'
REFERENCE_TOPIC = '/reference_pose'


@dataclass(frozen=True)
class HeadsetSequence:
    """
    One recorded headset sequence at the camera rate.

    Fields:
        name: the sequence (bag) name.
        motion: the source motion spec of the manifest ('' when unknown).
        split: train / val / test from the manifest ('' when unknown).
        rig: the rig's name.
        stamps_ns: (T,) camera stamps.
        views: (T, V, H, W) uint8 views at the student's input size, rig camera order.
        valid: (T, V) whether each view was recorded at that frame.
        headset: the headset poses (world frame, REP-103) and their velocities.
        ref_pos: (T, 24, 3) ground-truth body positions, or None without /reference_pose.
        ref_frames: (T,) source motion frame of each ground-truth pose, or None.

    """

    name: str
    motion: str
    split: str
    rig: str
    stamps_ns: np.ndarray
    views: np.ndarray
    valid: np.ndarray
    headset: HeadsetTrack
    ref_pos: Optional[np.ndarray]
    ref_frames: Optional[np.ndarray]

    @property
    def num_frames(self) -> int:
        """Return the number of frames."""
        return len(self.stamps_ns)


def downscale(view: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Resize a uint8 view to ``size`` = (height, width) by pixel-area averaging."""
    if view.shape == size:
        return view
    return cv2.resize(view, (size[1], size[0]), interpolation=cv2.INTER_AREA)


def _pose_arrays(msg: object) -> tuple[np.ndarray, np.ndarray]:
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.w, q.x, q.y, q.z])


def read_bag(path: Path, rig: Rig, view_size: tuple[int, int], name: str = '',
             motion: str = '', split: str = '') -> HeadsetSequence:
    """
    Read one headset bag into a ``HeadsetSequence`` (see the module docstring).

    Frames are the pose messages; a camera without an image at a pose's stamp leaves that
    view invalid (zeros). Raises PolicyInputError when the bag has no headset pose.
    """
    pre = rig_preprocessors(rig)
    cams = {f'/headset/{c.name}/image_raw': i for i, c in enumerate(rig.cameras)}
    with BagSource(str(path)) as bag:
        if POSE_TOPIC not in bag.topics:
            raise PolicyInputError(f'bag {path} has no {POSE_TOPIC}: it is not a headset '
                                   'recording (simxr dataset generate writes one)')
        store = bag.typestore
        types = {t: m.msgtype for t, m in bag.topics.items()}
        poses: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        images: dict[int, dict[int, np.ndarray]] = {}
        refs: dict[int, tuple[int, np.ndarray]] = {}
        wanted = [POSE_TOPIC, *[t for t in cams if t in types]]
        if REFERENCE_TOPIC in types:
            wanted.append(REFERENCE_TOPIC)
        for topic, _, data in bag.messages(wanted):
            msg = store.deserialize_cdr(data, types[topic])
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if topic == POSE_TOPIC:
                poses[stamp] = _pose_arrays(msg)
            elif topic == REFERENCE_TOPIC:
                refs[stamp] = (msg.frame, np.array([[b.position.x, b.position.y, b.position.z]
                                                    for b in msg.body_poses]))
            else:
                k = cams[topic]
                raw = np.asarray(msg.data, dtype=np.uint8).reshape(msg.height, msg.width)
                view = pre[k].for_raw_size(msg.width, msg.height)(raw)
                images.setdefault(stamp, {})[k] = downscale(view, view_size)
    stamps = np.array(sorted(poses), dtype=np.int64)
    if len(stamps) < 2:
        raise PolicyInputError(f'bag {path} has {len(stamps)} headset poses; a sequence needs '
                               'at least 2')
    v = len(rig.cameras)
    views = np.zeros((len(stamps), v, *view_size), dtype=np.uint8)
    valid = np.zeros((len(stamps), v), dtype=bool)
    for i, s in enumerate(stamps):
        for k, img in images.get(int(s), {}).items():
            views[i, k], valid[i, k] = img, True
    pos = np.stack([poses[int(s)][0] for s in stamps])
    quat = np.stack([poses[int(s)][1] for s in stamps])
    # Unit quaternions, as the node's runtime makes them (the same numbers on both paths).
    rot = quat_to_mat(quat / np.linalg.norm(quat, axis=1, keepdims=True))
    ref_pos = ref_frames = None
    if refs and all(int(s) in refs for s in stamps):
        ref_frames = np.array([refs[int(s)][0] for s in stamps], dtype=np.int64)
        ref_pos = np.stack([refs[int(s)][1] for s in stamps])
        if ref_pos.shape[1:] != (smpl.NUM_BODIES, 3):
            ref_pos = ref_frames = None
    return HeadsetSequence(name=name or Path(path).name, motion=motion, split=split,
                           rig=rig.name, stamps_ns=stamps, views=views, valid=valid,
                           headset=headset_track(pos, rot, stamps), ref_pos=ref_pos,
                           ref_frames=ref_frames)


def dataset_rig(folder: Path) -> Rig:
    """Return the rig recorded in a dataset folder's manifest."""
    manifest = _manifest(folder)
    return rig_from_dict(manifest['rig'], f'{folder}/manifest.json')


def _manifest(folder: Path) -> dict:
    path = Path(folder) / 'manifest.json'
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise PolicyInputError(f'{path} cannot be read ({exc}); give a folder written by '
                               '"simxr dataset generate"') from None


def read_dataset(folder: Path, view_size: tuple[int, int], splits: Sequence[str] = (),
                 limit: int = 0, progress: Optional[Callable[[int, int], None]] = None
                 ) -> list[HeadsetSequence]:
    """
    Read the sequences of a dataset folder (those of ``splits``; empty: all).

    ``limit`` keeps the first ``limit`` sequences (0: all). ``progress(done, total)``.
    """
    folder = Path(folder)
    manifest = _manifest(folder)
    rig = dataset_rig(folder)
    entries = [e for e in manifest.get('sequences', [])
               if not splits or e.get('split') in splits]
    if limit:
        entries = entries[:limit]
    out = []
    for i, e in enumerate(entries):
        out.append(read_bag(folder / e['bag'], rig, view_size, e['name'], e.get('motion', ''),
                            e.get('split', '')))
        if progress is not None:
            progress(i + 1, len(entries))
    return out


def read_bags(paths: Sequence[Path], rig_name: str, view_size: tuple[int, int]
              ) -> list[HeadsetSequence]:
    """Read loose bags recorded with rig ``rig_name`` (a name or a rig YAML)."""
    rig = find_rig(rig_name)
    return [read_bag(Path(p), rig, view_size) for p in paths]


class FrameStore:
    """
    Every sequence's views in one array, indexed by (sequence, frame).

    Training gathers a minibatch's views with one fancy index instead of a Python loop over
    sequences; ``features`` holds the encoder's cached per-view features when there are any.
    """

    def __init__(self, sequences: Sequence[HeadsetSequence]) -> None:
        """Concatenate the sequences' views and flags."""
        lengths = np.array([s.num_frames for s in sequences], dtype=np.int64)
        self.offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        self.lengths = lengths
        self.views = np.concatenate([s.views for s in sequences])
        self.valid = np.concatenate([s.valid for s in sequences])
        self.features: Optional[np.ndarray] = None

    def __len__(self) -> int:
        """Return the number of frames over all sequences."""
        return len(self.views)

    def index(self, motion: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """Rows of (sequence index, frame) pairs, frames clamped to the sequence."""
        frame = np.minimum(frame, self.lengths[motion] - 1)
        return self.offsets[motion] + frame
