"""
Retargeting a BVH skeleton's motion onto the SMPL humanoid by bone directions.

The source is posed by its own forward kinematics; every SMPL body then gets the world
rotation that points its rest bone (towards its main child) along the matching source bone,
so world-space bone directions and the (height-scaled) root path match the source. Twist is
taken from a secondary direction on the trunk (hip line for pelvis and torso, shoulder line for
chest and neck) and from the source joint's own rotation on the limbs (calibrated against the
swing-only solution); SMPL bodies without a source joint (e.g. thorax) are placed along the
chain by SMPL proportions; leaves (head, wrists, toes) copy the source's local rotation
relative to their parent, expressed in the parent's calibrated frame.
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np
from simxr_sim.errors import RetargetError

from .bvh import Bvh
from .grounding import ground_stance
from .motion import ground_align, Motion, PARENTS
from .rotations import (
    axis_angle_to_mat, frame_from_vectors, mat_to_quat, project_to_so3, quat_slerp, quat_to_mat,
    rotation_between,
)
from ..humanoid import smpl

B = smpl.body_index
# The child whose direction defines each body's main bone (None: a leaf).
PRIMARY_CHILD: dict[str, str | None] = {
    'Pelvis': 'Torso', 'L_Hip': 'L_Knee', 'R_Hip': 'R_Knee', 'Torso': 'Spine',
    'L_Knee': 'L_Ankle', 'R_Knee': 'R_Ankle', 'Spine': 'Chest', 'L_Ankle': 'L_Toe',
    'R_Ankle': 'R_Toe', 'Chest': 'Neck', 'L_Toe': None, 'R_Toe': None, 'Neck': 'Head',
    'L_Thorax': 'L_Shoulder', 'R_Thorax': 'R_Shoulder', 'Head': None,
    'L_Shoulder': 'L_Elbow', 'R_Shoulder': 'R_Elbow', 'L_Elbow': 'L_Wrist',
    'R_Elbow': 'R_Wrist', 'L_Wrist': 'L_Hand', 'R_Wrist': 'R_Hand', 'L_Hand': None,
    'R_Hand': None,
}
REQUIRED_BODIES = ('Pelvis', 'L_Hip', 'R_Hip', 'L_Knee', 'R_Knee', 'L_Ankle', 'R_Ankle',
                   'L_Shoulder', 'R_Shoulder', 'L_Elbow', 'R_Elbow')

# Joint maps: (source joint name, SMPL body), in priority order (first match wins per body).
BANDAI_MAP: tuple[tuple[str, str], ...] = (
    ('Hips', 'Pelvis'), ('Spine', 'Torso'), ('Chest', 'Chest'), ('Neck', 'Neck'),
    ('Head', 'Head'),
    ('UpperLeg_L', 'L_Hip'), ('LowerLeg_L', 'L_Knee'), ('Foot_L', 'L_Ankle'),
    ('Toes_L', 'L_Toe'), ('UpperLeg_R', 'R_Hip'), ('LowerLeg_R', 'R_Knee'),
    ('Foot_R', 'R_Ankle'), ('Toes_R', 'R_Toe'),
    ('Shoulder_L', 'L_Thorax'), ('UpperArm_L', 'L_Shoulder'), ('LowerArm_L', 'L_Elbow'),
    ('Hand_L', 'L_Wrist'), ('Shoulder_R', 'R_Thorax'), ('UpperArm_R', 'R_Shoulder'),
    ('LowerArm_R', 'R_Elbow'), ('Hand_R', 'R_Wrist'),
)
# CMU (cgspeed BVH) and Mixamo names, matched case-insensitively after any 'prefix:'.
GENERIC_MAP: tuple[tuple[str, str], ...] = (
    ('Hips', 'Pelvis'), ('Hip', 'Pelvis'), ('Pelvis', 'Pelvis'),
    ('LowerBack', 'Torso'), ('Spine', 'Torso'), ('Spine1', 'Spine'), ('Spine2', 'Chest'),
    ('Chest', 'Chest'), ('Spine3', 'Chest'), ('Neck', 'Neck'), ('Neck1', 'Head'),
    ('Head', 'Head'),
    ('LeftUpLeg', 'L_Hip'), ('LeftThigh', 'L_Hip'), ('LeftHip', 'L_Hip'),
    ('LeftLeg', 'L_Knee'), ('LeftKnee', 'L_Knee'), ('LeftShin', 'L_Knee'),
    ('LeftFoot', 'L_Ankle'), ('LeftAnkle', 'L_Ankle'), ('LeftToeBase', 'L_Toe'),
    ('LeftToe', 'L_Toe'),
    ('RightUpLeg', 'R_Hip'), ('RightThigh', 'R_Hip'), ('RightHip', 'R_Hip'),
    ('RightLeg', 'R_Knee'), ('RightKnee', 'R_Knee'), ('RightShin', 'R_Knee'),
    ('RightFoot', 'R_Ankle'), ('RightAnkle', 'R_Ankle'), ('RightToeBase', 'R_Toe'),
    ('RightToe', 'R_Toe'),
    ('LeftShoulder', 'L_Thorax'), ('LeftCollar', 'L_Thorax'), ('LeftArm', 'L_Shoulder'),
    ('LeftUpArm', 'L_Shoulder'), ('LeftUpperArm', 'L_Shoulder'), ('LeftForeArm', 'L_Elbow'),
    ('LeftLowArm', 'L_Elbow'), ('LeftElbow', 'L_Elbow'), ('LeftHand', 'L_Wrist'),
    ('LeftWrist', 'L_Wrist'), ('LeftHandIndex1', 'L_Hand'), ('LeftHandMiddle1', 'L_Hand'),
    ('LeftFingerBase', 'L_Hand'),
    ('RightShoulder', 'R_Thorax'), ('RightCollar', 'R_Thorax'), ('RightArm', 'R_Shoulder'),
    ('RightUpArm', 'R_Shoulder'), ('RightUpperArm', 'R_Shoulder'),
    ('RightForeArm', 'R_Elbow'), ('RightLowArm', 'R_Elbow'), ('RightElbow', 'R_Elbow'),
    ('RightHand', 'R_Wrist'), ('RightWrist', 'R_Wrist'), ('RightHandIndex1', 'R_Hand'),
    ('RightHandMiddle1', 'R_Hand'), ('RightFingerBase', 'R_Hand'),
)
# A BVH written from the SMPL skeleton itself (see ``motion_to_bvh``).
SMPL_MAP: tuple[tuple[str, str], ...] = tuple((n, n) for n in smpl.BODY_NAMES)
JOINT_MAPS: dict[str, tuple[tuple[str, str], ...]] = {
    'bandai': BANDAI_MAP, 'generic': GENERIC_MAP, 'smpl': SMPL_MAP,
}
UNITS = {'m': 1.0, 'cm': 0.01, 'mm': 0.001, 'inch': 0.0254}
GROUND_MODES = ('stance', 'clip')
# Z-up from a Y-up source: (x, y, z)_yup -> (z, x, y)_zup, a proper rotation.
YUP_TO_ZUP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclasses.dataclass(frozen=True)
class RetargetConfig:
    """
    Options of BVH retargeting.

    Fields:
        joint_map: 'auto' (the shipped map that matches most bodies), 'bandai', 'generic',
            'smpl'; or pass an explicit map to :func:`retarget_bvh`.
        units: 'auto' (from the leg length: < 3 m, < 45 inch, < 300 cm, else mm), 'm', 'cm',
            'mm' or 'inch'.
        up_axis: 'auto' (the axis the trunk points along), 'y' or 'z'.
        height_scale: size of the target humanoid relative to neutral SMPL.
        scale_by: 'legs' scales the root path by the hip-to-ankle length ratio (keeps strides
            consistent with the feet); 'height' by leg plus pelvis-to-head chain lengths.
        ground: put the motion on the floor (z = 0), the way ``ground_mode`` says.
        ground_mode: 'stance' (each frame's planted foot on the floor,
            :func:`grounding.ground_stance`: retargeted walks otherwise float 10-50 mm above
            it) or 'clip' (the clip's lowest foot point once, :func:`motion.ground_align`).
        foot_skate: run :func:`cleanup.reduce_foot_skate` after ground alignment.
        trunk_rest: the rest directions the trunk bones are aimed with: 'smpl' (SMPL's
            leaning offsets: trunk bone directions match the source exactly), 'source' (the
            source's zero pose), 'upright' (a vertical T-pose trunk), or 'auto' ('source'
            when the zero pose stands upright, else 'upright'; see _trunk_rest_directions).
        foot_rest: the rest direction the ankle-to-toe bones are aimed with: 'flat' (the
            source foot's pitch where it is planted is SMPL's flat foot; see
            _foot_rest_directions) or 'smpl' (SMPL's own rest offset: a rig whose toe joint
            sits lower than SMPL's, as Bandai's does, then stands on tiptoe).

    """

    joint_map: str = 'auto'
    units: str = 'auto'
    up_axis: str = 'auto'
    height_scale: float = 1.0
    scale_by: str = 'legs'
    ground: bool = True
    ground_mode: str = 'stance'
    foot_skate: bool = False
    trunk_rest: str = 'auto'
    foot_rest: str = 'flat'


@dataclasses.dataclass(frozen=True)
class RetargetResult:
    """
    A retargeted motion and what it was computed from (for metrics).

    ``source_positions`` (T, 24, 3) are the source joints (and chain-interpolated points) that
    each SMPL body was aimed at, in metres, Z up, scaled by ``scale`` and shifted like the
    motion; ``mapped`` (24,) marks bodies with a source joint of their own.
    """

    motion: Motion
    source_positions: np.ndarray
    mapped: np.ndarray
    scale: float
    unit_scale: float
    joint_map: Mapping[str, str]


def _norm_name(name: str) -> str:
    return name.split(':')[-1].replace(' ', '').lower()


def resolve_joint_map(bvh: Bvh, joint_map: str | Sequence[tuple[str, str]] | Mapping[str, str]
                      ) -> dict[str, str]:
    """SMPL body -> source joint name, for the joints this BVH has."""
    if isinstance(joint_map, str):
        if joint_map == 'auto':
            cands = [resolve_joint_map(bvh, m) for m in JOINT_MAPS.values()]
            return max(cands, key=len)
        if joint_map not in JOINT_MAPS:
            raise RetargetError(
                f'unknown joint map {joint_map!r}; choose auto or {", ".join(JOINT_MAPS)}')
        pairs: Sequence[tuple[str, str]] = JOINT_MAPS[joint_map]
    elif isinstance(joint_map, Mapping):
        pairs = list(joint_map.items())
    else:
        pairs = list(joint_map)
    names = {_norm_name(j.name): j.name for j in bvh.joints if not j.end_site}
    out: dict[str, str] = {}
    for src, body in pairs:
        if body not in smpl.BODY_NAMES:
            raise RetargetError(f'joint map target {body!r} is not an SMPL body')
        key = _norm_name(src)
        if body not in out and key in names and names[key] not in out.values():
            out[body] = names[key]
    return out


def _check_map(m: dict[str, str], bvh: Bvh) -> None:
    missing = [b for b in REQUIRED_BODIES if b not in m]
    if not any(b in m for b in ('Chest', 'Neck', 'Head')):
        missing.append('Chest/Neck/Head')
    if missing:
        raise RetargetError(
            f'the joint map leaves required SMPL bodies unmapped: {", ".join(missing)}; BVH '
            f'joints are {", ".join(bvh.names)}. Pass an explicit map (source name -> body).')


def _chain_length(pos: np.ndarray, idx: list[int]) -> float:
    """Mean over frames of the summed segment lengths along joint indices ``idx``."""
    seg = np.linalg.norm(np.diff(pos[:, idx], axis=1), axis=-1)
    return float(seg.sum(axis=1).mean())


def _units_scale(units: str, leg_raw: float) -> float:
    if units == 'auto':
        if leg_raw < 3.0:
            return UNITS['m']
        if leg_raw < 45.0:
            return UNITS['inch']
        if leg_raw < 300.0:
            return UNITS['cm']
        return UNITS['mm']
    if units not in UNITS:
        raise RetargetError(f'unknown units {units!r}; choose auto or {", ".join(UNITS)}')
    return UNITS[units]


def _up_matrix(up: str, pos: np.ndarray, pelvis: int, top: int) -> np.ndarray:
    if up == 'auto':
        trunk = np.mean(pos[:, top] - pos[:, pelvis], axis=0)
        axis = int(np.argmax(np.abs(trunk)))
        if axis == 0:
            raise RetargetError('cannot tell the up axis (the trunk lies along x); pass up_axis')
        if trunk[axis] < 0:
            raise RetargetError('the trunk points down the up axis (upside-down source?)')
        up = 'yz'[axis - 1]
    if up == 'y':
        return YUP_TO_ZUP
    if up == 'z':
        return np.eye(3)
    raise RetargetError(f'unknown up axis {up!r}; choose auto, y or z')


def smpl_rest_positions(height_scale: float = 1.0) -> np.ndarray:
    """Rest (T-pose) body positions (24, 3) relative to the pelvis, m."""
    off = smpl.OFFSETS * height_scale
    pos = np.zeros((smpl.NUM_BODIES, 3))
    for i in range(1, smpl.NUM_BODIES):
        pos[i] = pos[PARENTS[i]] + off[i]
    return pos


def _leg_length(pos: np.ndarray, m: Mapping[str, int]) -> float:
    return 0.5 * sum(_chain_length(pos, [m[f'{s}_Hip'], m[f'{s}_Knee'], m[f'{s}_Ankle']])
                     for s in 'LR')


def _trunk_length(pos: np.ndarray, m: Mapping[str, int]) -> float:
    chain = [m[b] for b in ('Pelvis', 'Torso', 'Spine', 'Chest', 'Neck', 'Head') if b in m]
    return _chain_length(pos, chain)


def retarget_bvh(bvh: Bvh, config: RetargetConfig = RetargetConfig(),
                 joint_map: Sequence[tuple[str, str]] | Mapping[str, str] | None = None,
                 name: str = '', source: Mapping[str, str] | None = None) -> Motion:
    """Retarget a parsed BVH onto the SMPL humanoid (see the module docstring)."""
    return retarget_bvh_detailed(bvh, config, joint_map, name, source).motion


def retarget_bvh_detailed(bvh: Bvh, config: RetargetConfig = RetargetConfig(),
                          joint_map: Sequence[tuple[str, str]] | Mapping[str, str] | None = None,
                          name: str = '', source: Mapping[str, str] | None = None
                          ) -> RetargetResult:
    """Retarget and return the motion with the aimed-at source points (for metrics)."""
    if config.ground_mode not in GROUND_MODES:
        raise RetargetError(f'ground_mode must be {" or ".join(GROUND_MODES)}, got '
                            f'{config.ground_mode!r}')
    if config.foot_rest not in ('flat', 'smpl'):
        raise RetargetError(f'foot_rest must be flat or smpl, got {config.foot_rest!r}')
    jmap = resolve_joint_map(bvh, joint_map if joint_map is not None else config.joint_map)
    _check_map(jmap, bvh)
    if config.trunk_rest not in ('auto', 'smpl', 'source', 'upright'):
        raise RetargetError(f'trunk_rest must be auto, smpl, source or upright, got '
                            f'{config.trunk_rest!r}')
    if config.scale_by not in ('legs', 'height'):
        raise RetargetError(f'scale_by must be "legs" or "height", got {config.scale_by!r}')
    if not config.height_scale > 0:
        raise RetargetError(f'height_scale must be positive, got {config.height_scale}')
    src_idx = {b: bvh.index(n) for b, n in jmap.items()}
    raw_pos, raw_rot = bvh.fk()
    leg_raw = _leg_length(raw_pos, src_idx)
    unit = _units_scale(config.units, leg_raw)
    top = next(src_idx[b] for b in ('Head', 'Neck', 'Chest') if b in src_idx)
    c = _up_matrix(config.up_axis, raw_pos, src_idx['Pelvis'], top)
    pos = np.einsum('ij,tkj->tki', c, raw_pos) * unit
    rot = np.einsum('ij,tkjl->tkil', c, raw_rot)

    hs = config.height_scale
    rest = smpl_rest_positions(hs)
    body_idx = {b: k for k, b in enumerate(smpl.BODY_NAMES)}
    if config.scale_by == 'legs':
        scale = _leg_length(rest[None], body_idx) / (leg_raw * unit)
    else:
        smpl_h = _leg_length(rest[None], body_idx) + _trunk_length(
            rest[None], {b: body_idx[b] for b in src_idx})
        scale = smpl_h / ((leg_raw + _trunk_length(raw_pos, src_idx)) * unit)
    pos = pos * scale
    t = bvh.num_frames

    # Aim points: mapped source joints, or points along the chain between mapped bodies.
    aim = np.full((t, smpl.NUM_BODIES, 3), np.nan)
    mapped = np.zeros(smpl.NUM_BODIES, dtype=bool)
    for b, k in src_idx.items():
        aim[:, B(b)] = pos[:, k]
        mapped[B(b)] = True
    _interpolate_chains(aim, mapped, rest)

    trunk_rest = _trunk_rest_directions(bvh, c, src_idx, rest, config.trunk_rest)
    if config.foot_rest == 'flat':
        trunk_rest.update(_foot_rest_directions(aim, rest))
    world = _solve_world_rotations(aim, mapped, rot, src_idx, rest, trunk_rest)
    local = world.copy()
    for i in range(1, smpl.NUM_BODIES):
        local[:, i] = np.swapaxes(world[:, PARENTS[i]], -1, -2) @ world[:, i]
    meta = {'importer': 'bvh', 'joint_map': ','.join(f'{k}={v}' for k, v in jmap.items()),
            'unit_scale': f'{unit:g}', 'root_scale': f'{scale:.6f}', 'scale_by': config.scale_by}
    meta.update(source or {})
    motion = Motion(aim[:, 0].copy(), mat_to_quat(local), bvh.fps, name=name, source=meta,
                    height_scale=hs)
    if config.ground:
        before = motion.root_trans[:, 2]
        motion = ground_stance(motion) if config.ground_mode == 'stance' else \
            ground_align(motion)
        aim = aim.copy()
        aim[..., 2] += (motion.root_trans[:, 2] - before)[:, None]
    if config.foot_skate:
        from .cleanup import reduce_foot_skate
        motion = reduce_foot_skate(motion)
    return RetargetResult(motion, aim, mapped, float(scale), float(unit), dict(jmap))


def _interpolate_chains(aim: np.ndarray, mapped: np.ndarray, rest: np.ndarray) -> None:
    """Fill unmapped bodies between a mapped ancestor and a mapped primary descendant."""
    names = smpl.BODY_NAMES
    for i in range(1, smpl.NUM_BODIES):
        if mapped[i]:
            continue
        anc = PARENTS[i]
        while anc >= 0 and not mapped[anc]:
            anc = PARENTS[anc]
        chain = [i]
        child = PRIMARY_CHILD[names[i]]
        while child is not None and not mapped[B(child)]:
            chain.append(B(child))
            child = PRIMARY_CHILD[child]
        if anc < 0 or child is None:
            continue
        desc = B(child)
        # Path from anc through i to desc along the rest skeleton.
        path = [anc] + _path_down(anc, i) + chain[1:] + [desc]
        seg = np.linalg.norm(np.diff(rest[path], axis=0), axis=-1)
        cum = np.cumsum(seg)
        frac = cum[path.index(i) - 1] / max(cum[-1], 1e-9)
        aim[:, i] = (1 - frac) * aim[:, anc] + frac * aim[:, desc]


def _path_down(anc: int, i: int) -> list[int]:
    """Bodies strictly below ``anc`` down to and including ``i``."""
    out = [i]
    while PARENTS[out[-1]] != anc:
        out.append(PARENTS[out[-1]])
    return out[::-1]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _mean_rotation(m: np.ndarray) -> np.ndarray:
    return project_to_so3(np.sum(m, axis=0))


# Bones of the trunk, pelvis to head. SMPL's rest offsets lean (the neck 38 deg forward,
# the chest 11 deg back); a source rig's trunk bones in *its* rest pose do not. Aiming
# SMPL's rest bones along the source bones would carry that difference into the pelvis,
# chest and head (the headset would look up), so the trunk is aimed with the source's own
# rest directions instead (see _trunk_rest_directions).
TRUNK_BONES = (('Pelvis', 'Torso'), ('Torso', 'Spine'), ('Spine', 'Chest'), ('Chest', 'Neck'),
               ('Neck', 'Head'))
_UPRIGHT_REST_DEG = 30.0


def _zero_pose_positions(bvh: Bvh) -> np.ndarray:
    """Return joint positions (J, 3) of the all-zero-rotation pose, source units and axes."""
    frame = np.zeros((1, bvh.frames.shape[1]))
    for joint, columns in zip(bvh.joints, bvh.channel_slices()):
        for c, channel in zip(range(columns.start, columns.stop), joint.channels):
            if channel.endswith('position'):
                frame[0, c] = joint.offset['XYZ'.index(channel[0])]
    pos, _ = dataclasses.replace(bvh, frames=frame).fk()
    return pos[0]


def _trunk_rest_directions(bvh: Bvh, up: np.ndarray, src_idx: Mapping[str, int],
                           rest: np.ndarray, mode: str) -> dict[tuple[str, str], np.ndarray]:
    """
    Return the rest vector to aim each trunk bone with, in SMPL's frame (m).

    If the source's zero-rotation pose stands upright (its trunk within 30 deg of up, as in
    T-pose rigs such as CMU or an SMPL export), a trunk bone whose ends are both mapped uses
    the source's own zero-pose direction. Rigs whose zero pose is not a posture (Bandai's
    bones all lie along local x) get an upright trunk, the posture a T-pose has.
    """
    if mode == 'smpl':
        return {}
    zero = np.einsum('ij,kj->ki', up, _zero_pose_positions(bvh))
    top = next(b for b in ('Head', 'Neck', 'Chest') if b in src_idx)
    trunk = zero[src_idx[top]] - zero[src_idx['Pelvis']]
    cos_up = trunk[2] / max(np.linalg.norm(trunk), 1e-12)
    upright = cos_up > np.cos(np.radians(_UPRIGHT_REST_DEG))
    use_source = mode == 'source' or (mode == 'auto' and upright)
    out = {}
    for a, b in TRUNK_BONES:
        length = np.linalg.norm(rest[B(b)] - rest[B(a)])
        if use_source and a in src_idx and b in src_idx:
            d = zero[src_idx[b]] - zero[src_idx[a]]
            out[(a, b)] = length * d / max(np.linalg.norm(d), 1e-12)
        elif use_source:
            continue  # an interpolated body: SMPL's own rest offset
        else:
            out[(a, b)] = np.array([0.0, 0.0, length])
    return out


FOOT_BONES = (('L_Ankle', 'L_Toe'), ('R_Ankle', 'R_Toe'))
#: Planted frames: the toe within this of its lowest height in the clip (m), the ankle too.
_PLANTED_TOE_M, _PLANTED_ANKLE_M = 0.015, 0.02


def _foot_rest_directions(aim: np.ndarray, rest: np.ndarray
                          ) -> dict[tuple[str, str], np.ndarray]:
    """
    Return the rest vector to aim each ankle-to-toe bone with, so a planted foot is flat.

    Rigs place the toe joint differently: Bandai's sits ~40 deg below its ankle, SMPL's
    ~22 deg. Aimed along the source bone with SMPL's rest offset, a flat source foot becomes
    an SMPL foot pitched ~18 deg toes-down: the heel box off the floor and the ankle 4-8 cm
    high in every standing frame (measured on the Bandai clips), a reference no simulated
    body can stand on. Here the rest vector keeps SMPL's length and heading but takes the
    source bone's median pitch over the frames where that foot is planted (toe and ankle at
    their lowest in the clip); a foot with no such frame keeps SMPL's offset.
    """
    out = {}
    for a, b in FOOT_BONES:
        ankle, toe = aim[:, B(a)], aim[:, B(b)]
        if np.any(np.isnan(ankle)) or np.any(np.isnan(toe)):
            continue
        planted = (toe[:, 2] < toe[:, 2].min() + _PLANTED_TOE_M) & \
            (ankle[:, 2] < ankle[:, 2].min() + _PLANTED_ANKLE_M)
        if not planted.any():
            continue
        bone = toe[planted] - ankle[planted]
        pitch = float(np.median(np.arctan2(-bone[:, 2], np.linalg.norm(bone[:, :2], axis=1))))
        smpl_bone = rest[B(b)] - rest[B(a)]
        flat = np.linalg.norm(smpl_bone[:2])
        heading = smpl_bone[:2] / max(flat, 1e-12)
        length = np.linalg.norm(smpl_bone)
        out[(a, b)] = length * np.array([heading[0] * np.cos(pitch), heading[1] * np.cos(pitch),
                                         -np.sin(pitch)])
    return out


def _solve_world_rotations(aim: np.ndarray, mapped: np.ndarray, src_rot: np.ndarray,
                           src_idx: Mapping[str, int], rest: np.ndarray,
                           trunk_rest: Mapping[tuple[str, str], np.ndarray]) -> np.ndarray:
    t = aim.shape[0]
    names = smpl.BODY_NAMES
    world = np.broadcast_to(np.eye(3), (t, smpl.NUM_BODIES, 3, 3)).copy()
    calib: dict[int, np.ndarray] = {}
    hinge: dict[str, np.ndarray | None] = {}

    def vec(a: str, b: str) -> tuple[np.ndarray, np.ndarray] | None:
        """Aimed and rest vectors from body a to body b (None if not available)."""
        ia, ib = B(a), B(b)
        v = aim[:, ib] - aim[:, ia]
        if np.any(np.isnan(v)):
            return None
        rest_v = trunk_rest.get((a, b), rest[ib] - rest[ia])
        return v, np.broadcast_to(rest_v, v.shape)

    def shoulder_line() -> tuple[np.ndarray, np.ndarray] | None:
        return vec('R_Shoulder', 'L_Shoulder')

    hip_line = vec('R_Hip', 'L_Hip')
    sh_line = shoulder_line()

    def frame_align(primary: tuple[np.ndarray, np.ndarray],
                    secondary: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        dst = frame_from_vectors(primary[0], secondary[0])
        src = frame_from_vectors(primary[1], secondary[1])
        return dst @ np.swapaxes(src, -1, -2)

    for i, name in enumerate(names):
        parent_rot = world[:, PARENTS[i]] if i > 0 else np.broadcast_to(np.eye(3), (t, 3, 3))
        child = PRIMARY_CHILD[name]
        prim = vec(name, child) if child is not None else None
        if prim is not None and np.any(np.linalg.norm(prim[0], axis=-1) < 1e-6):
            prim = None
        if name == 'Pelvis':
            up = vec('Pelvis', 'Torso')
            if up is None:
                raise RetargetError('cannot place the trunk above the pelvis')
            world[:, i] = frame_align(hip_line, up)
        elif name in ('Torso', 'Spine', 'Chest', 'Neck') and prim is not None:
            if name == 'Torso' or sh_line is None:
                sec = hip_line
            elif name == 'Spine':
                sec = (_unit(hip_line[0]) + _unit(sh_line[0]),
                       _unit(hip_line[1]) + _unit(sh_line[1]))
            else:
                sec = sh_line
            world[:, i] = frame_align(prim, sec)
        elif name in _HINGE_CHILDREN and hinge.get(name) is not None and prim is not None:
            # Knees and elbows: the hinge angle found with the parent's twist, then the
            # smallest correction onto the aimed direction.
            d, u0 = prim
            axis = np.array(_HINGES[_HINGE_CHILDREN[name]][2])
            guess = parent_rot @ axis_angle_to_mat(hinge[name][:, None] * axis)
            world[:, i] = rotation_between(np.einsum('tij,tj->ti', guess, u0), d) @ guess
        elif prim is not None and mapped[i]:
            world[:, i], alpha = _limb_rotation(
                name, prim, parent_rot, src_rot[:, src_idx[name]], vec)
            if name in _HINGES:
                hinge[_HINGES[name][0]] = alpha
        elif prim is not None:
            d, u0 = prim
            world[:, i] = rotation_between(
                np.einsum('tij,tj->ti', parent_rot, u0), d) @ parent_rot
        elif mapped[i] and i > 0 and names[PARENTS[i]] in src_idx:
            p = PARENTS[i]
            r_par = src_rot[:, src_idx[names[p]]]
            if p not in calib:
                calib[p] = _mean_rotation(np.swapaxes(r_par, -1, -2) @ world[:, p])
            m = calib[p]
            local_src = np.swapaxes(r_par, -1, -2) @ src_rot[:, src_idx[name]]
            world[:, i] = parent_rot @ m.T @ local_src @ m
        else:
            world[:, i] = parent_rot
    return world


# Limb roots whose twist comes from the plane of the bend below them, with the hinge of
# that bend: (child, grandchild, hinge axis in the child's frame, sign of flexion).
_HINGES = {
    'L_Hip': ('L_Knee', 'L_Ankle', (0.0, 1.0, 0.0), 1.0),
    'R_Hip': ('R_Knee', 'R_Ankle', (0.0, 1.0, 0.0), 1.0),
    'L_Shoulder': ('L_Elbow', 'L_Wrist', (0.0, 0.0, 1.0), -1.0),
    'R_Shoulder': ('R_Elbow', 'R_Wrist', (0.0, 0.0, 1.0), 1.0),
}
_HINGE_CHILDREN = {v[0]: k for k, v in _HINGES.items()}
_BENT = np.sin(np.radians(25.0))


def _hinge_angle(a: np.ndarray, b: np.ndarray, h: np.ndarray, sign: float,
                 cos_target: np.ndarray) -> np.ndarray:
    """Angles alpha (T,) with angle(a, R_h(alpha) b) = acos(cos_target), flexion side."""
    b_par = (b @ h) * h
    b_perp = b - b_par
    c = a @ b_par
    p = a @ b_perp
    q = a @ np.cross(h, b)
    rho = max(float(np.hypot(p, q)), 1e-12)
    phi = np.arctan2(q, p)
    want = np.linalg.norm(a) * np.linalg.norm(b) * cos_target
    return phi + sign * np.arccos(np.clip((want - c) / rho, -1.0, 1.0))


def _limb_rotation(name: str, prim: tuple[np.ndarray, np.ndarray], parent_rot: np.ndarray,
                   r_src: np.ndarray, vec) -> tuple[np.ndarray, np.ndarray | None]:
    """
    World rotation of a limb body whose bone direction is ``prim`` (aimed, rest).

    Twist: from the bend plane of the next joint, treated as a hinge, where it is bent
    (hips, shoulders); else from the source joint's own rotation through a constant
    calibration, estimated on the bent frames (or, failing those, near the rest direction).
    Also returns the hinge angle of the next joint (or None).
    """
    d, u0 = prim
    t = d.shape[0]
    u0 = u0[0]
    rest_dir = np.einsum('tij,j->ti', parent_rot, u0)
    swing = rotation_between(rest_dir, d) @ parent_rot
    plane, alpha = None, None
    weight = np.zeros(t)
    if name in _HINGES:
        child, grand, axis, sign = _HINGES[name]
        lower = vec(child, grand)
        if lower is not None:
            h = np.array(axis)
            b = lower[1][0]
            cos = np.sum(_unit(d) * _unit(lower[0]), axis=-1)
            alpha = _hinge_angle(u0, b, h, sign, cos)
            bent_rest = np.einsum('tij,j->ti', axis_angle_to_mat(alpha[:, None] * h), b)
            dst = frame_from_vectors(d, lower[0])
            src = frame_from_vectors(np.broadcast_to(u0, d.shape), bent_rest)
            plane = dst @ np.swapaxes(src, -1, -2)
            weight = np.clip(np.abs(np.sin(alpha)) / _BENT, 0.0, 1.0)
    if plane is not None and weight.sum() > 1.0:
        ref, w = plane, weight
    else:
        cos = np.sum(_unit(rest_dir) * _unit(d), axis=-1)
        ref, w = swing, np.exp(-(1.0 - np.clip(cos, -1.0, 1.0)) / 0.15) + 1e-3
    m = _mean_rotation(w[:, None, None] * (np.swapaxes(r_src, -1, -2) @ ref))
    guess = r_src @ m
    out = rotation_between(np.einsum('tij,j->ti', guess, u0), d) @ guess
    if plane is not None:
        out = quat_to_mat(quat_slerp(mat_to_quat(out), mat_to_quat(plane), weight[:, None]))
    return out, alpha
