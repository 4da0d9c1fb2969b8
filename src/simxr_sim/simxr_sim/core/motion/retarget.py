"""
Retargeting a BVH skeleton's motion onto the SMPL humanoid by bone directions.

The source is posed by its own forward kinematics, mapped joint by joint (``JOINT_MAPS``),
turned Z-up, scaled to SMPL's legs or height and, after the solve, grounded. Every SMPL body
then gets the world rotation that points its rest bone (towards its main child) along the
matching source bone (``retarget_solve.py``), so world-space bone directions and the
(height-scaled) root path match the source.
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np
from simxr_sim.errors import RetargetError

from .bvh import Bvh
from .grounding import ground_stance
from .motion import ground_align, Motion, PARENTS
from .retarget_solve import (  # noqa: F401 (PRIMARY_CHILD: re-export)
    foot_rest_directions, interpolate_chains, PRIMARY_CHILD, solve_world_rotations,
    trunk_rest_directions,
)
from .rotations import mat_to_quat
from ..humanoid import smpl

B = smpl.body_index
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
            when the zero pose stands upright, else 'upright'; see trunk_rest_directions).
        foot_rest: the rest direction the ankle-to-toe bones are aimed with: 'flat' (the
            source foot's pitch where it is planted is SMPL's flat foot; see
            foot_rest_directions) or 'smpl' (SMPL's own rest offset: a rig whose toe joint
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
    interpolate_chains(aim, mapped, rest)

    trunk_rest = trunk_rest_directions(bvh, c, src_idx, rest, config.trunk_rest)
    if config.foot_rest == 'flat':
        trunk_rest.update(foot_rest_directions(aim, rest))
    world = solve_world_rotations(aim, mapped, rot, src_idx, rest, trunk_rest)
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
