"""
The retargeting's solve: world rotations of the SMPL bodies from the aimed-at source points.

Each body gets the world rotation that points its rest bone (towards ``PRIMARY_CHILD``) along
the matching source bone; twist comes from a secondary direction on the trunk (hip line for
pelvis and torso, shoulder line for chest and neck) and from the source joint's own rotation
on the limbs (calibrated against the swing-only solution). Unmapped bodies between mapped ones
are placed along the chain by SMPL proportions; leaves copy the source's local rotation.
``core/motion/retarget.py`` drives it (units, scale, up axis, grounding).
"""

from __future__ import annotations

import dataclasses
from typing import Mapping

import numpy as np
from simxr_sim.errors import RetargetError

from .bvh import Bvh
from .motion import PARENTS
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


def interpolate_chains(aim: np.ndarray, mapped: np.ndarray, rest: np.ndarray) -> None:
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
# rest directions instead (see trunk_rest_directions).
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


def trunk_rest_directions(bvh: Bvh, up: np.ndarray, src_idx: Mapping[str, int],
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


def foot_rest_directions(aim: np.ndarray, rest: np.ndarray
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


def solve_world_rotations(aim: np.ndarray, mapped: np.ndarray, src_rot: np.ndarray,
                          src_idx: Mapping[str, int], rest: np.ndarray,
                          trunk_rest: Mapping[tuple[str, str], np.ndarray]) -> np.ndarray:
    """
    Return each SMPL body's world rotation per frame (T, 24, 3, 3), root first.

    ``aim`` holds the points each body's bone is aimed at (T, 24, 3; ``mapped`` marks those
    from a source joint), ``src_rot`` the source joints' world rotations, ``rest`` SMPL's rest
    positions and ``trunk_rest`` the rest vectors that override SMPL's for some bones.
    """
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
