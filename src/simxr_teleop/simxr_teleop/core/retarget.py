"""
Retargeting: the avatar's 24 SMPL body poses to a robot's joint angles, one frame at a time.

Two stages per frame:

1. Kinematic mapping: joint angles read straight off the avatar (waist yaw from the
   pelvis-chest twist, elbow and knee flexion from bone angles) form the posture reference.
2. Damped least-squares inverse kinematics on the robot's MuJoCo model (``mj_jacSite``) over
   key points: pelvis position and orientation, feet (position and orientation), hands and head
   (position), each matched to the avatar body it names. Limb key points are matched relative
   to an anchor (hip, shoulder, pelvis), scaled by the robot's limb length over the avatar's;
   the pelvis position is scaled by the leg ratio. The robot's base is a free joint in the
   IK model only, so that the joint angles are those of a robot standing where the avatar
   stands; the bridge commands the joint angles.

Joint limits are respected by projection after each step; temporal smoothness comes from
warm-starting at the previous frame's solution, a cost on the change from it, and an optional
exponential filter. Quaternions are MuJoCo ``wxyz``; world frame REP-103 (z up); metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import mujoco
import numpy as np
from simxr_sim.core.humanoid import smpl

from simxr_teleop.core.robot import RobotDescription
from simxr_teleop.core.robot_model import build_model, joint_index, ModelOptions
from simxr_teleop.errors import RetargetError


@dataclass(frozen=True)
class RetargetConfig:
    """IK settings; costs are weights of squared errors (m, rad)."""

    iterations: int = 8               # IK steps per frame (warm-started)
    first_frame_iterations: int = 60  # IK steps for the first frame after a reset
    damping: float = 1e-4             # Levenberg-Marquardt damping of each step
    posture_weight: float = 2e-3      # pull towards the nominal pose (rad^-2)
    mapping_weight: float = 2e-2      # pull towards the kinematically mapped angles
    smoothness_weight: float = 2e-3   # cost of change from the previous frame's solution
    tolerance: float = 1e-5           # stop iterating when the step's norm is below this
    output_filter: float = 0.0        # exponential filter of the output (0: off, < 1)
    max_step: float = 0.5             # rad; largest joint change of one IK step


@dataclass(frozen=True)
class RetargetResult:
    """One retargeted frame."""

    joint_positions: np.ndarray    # driven joints, description order (rad)
    base_pos: np.ndarray           # IK base (pelvis) position (m, world)
    base_quat: np.ndarray          # IK base orientation (wxyz, world)
    position_errors: dict          # key point -> error (m): anchored ones relative to anchor
    orientation_errors: dict       # key point -> error (rad), where weighted
    iterations: int


# MuJoCo's own single-rotation routines, not simxr_sim's batched rotations module: these run
# inside the IK iterations (per key point, per iteration), where mju_* is some 30x faster
# per call than the numpy batch code (measured: 41 us against 1.2 ms on the busy 2 cores).
def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=np.float64))
    return mat.reshape(3, 3)


def _rotvec(mat: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle) of a rotation matrix."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat).reshape(9))
    if quat[0] < 0:
        quat = -quat
    vel = np.zeros(3)
    mujoco.mju_quat2Vel(vel, quat, 1.0)
    return vel


def _twist_angle(parent_quat: np.ndarray, child_quat: np.ndarray, axis: np.ndarray) -> float:
    """Signed rotation of child relative to parent about ``axis`` (parent frame)."""
    rel = np.zeros(4)
    neg = np.zeros(4)
    mujoco.mju_negQuat(neg, parent_quat)
    mujoco.mju_mulQuat(rel, neg, child_quat)
    angle = 2.0 * np.arctan2(float(np.dot(rel[1:], axis)), float(rel[0]))
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def _bend_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Angle between the bones a->b and b->c (0 when straight)."""
    u, v = b - a, c - b
    cos = np.dot(u, v) / max(np.linalg.norm(u) * np.linalg.norm(v), 1e-9)
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


def validate_avatar(body_pos: np.ndarray, body_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the avatar arrays as float64, or raise RetargetError saying what is wrong."""
    pos = np.asarray(body_pos, dtype=np.float64)
    quat = np.asarray(body_quat, dtype=np.float64)
    if pos.shape != (smpl.NUM_BODIES, 3) or quat.shape != (smpl.NUM_BODIES, 4):
        raise RetargetError(f'the avatar needs {smpl.NUM_BODIES} body poses in SMPL order; '
                            f'got positions {pos.shape} and quaternions {quat.shape}')
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
        raise RetargetError('the avatar state holds NaN or Inf values')
    norms = np.linalg.norm(quat, axis=1)
    if np.any(norms < 0.5) or np.any(norms > 1.5):
        raise RetargetError('the avatar state holds quaternions that are not unit length')
    return pos, quat / norms[:, None]


class Retargeter:
    """Per-frame retargeting of one avatar to one robot (keeps the previous solution)."""

    def __init__(self, desc: RobotDescription, config: RetargetConfig = RetargetConfig()):
        self.desc = desc
        self.config = config
        self.model = build_model(desc, ModelOptions(base='free', gravity=False))
        self.data = mujoco.MjData(self.model)
        self.joints = joint_index(self.model, desc.joints)
        self.driven = joint_index(self.model, desc.driven())
        self._driven_in_all = np.array([desc.joint_names.index(n) for n in self.driven.names])
        nv = self.model.nv
        self._hinge_dofs = self.joints.dof
        self._site = {s.name: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, s.name)
                      for s in desc.sites}
        self.nominal = desc.pose_vector(desc.nominal_pose, desc.joint_names)
        self.scales = self._measure_scales()
        self._mapped = [(desc.joint_names.index(m.joint), m) for m in desc.mappings]
        w = np.full(len(self.joints.names), config.posture_weight)
        for i, _ in self._mapped:
            w[i] = config.mapping_weight
        self._posture_w = w
        self._jacp = np.zeros((3, nv))
        self._jacr = np.zeros((3, nv))
        self._jacp_anchor = np.zeros((3, nv))
        self._jacr_dummy = np.zeros((3, nv))
        self._prev_qpos: Optional[np.ndarray] = None
        self._prev_out: Optional[np.ndarray] = None

    # --- set-up ---------------------------------------------------------------------------
    def _site_positions(self, hinges: np.ndarray) -> dict[str, np.ndarray]:
        self.data.qpos[:] = 0.0
        self.data.qpos[3] = 1.0
        self.data.qpos[self.joints.qpos] = hinges
        mujoco.mj_kinematics(self.model, self.data)
        return {n: self.data.site_xpos[i].copy() for n, i in self._site.items()}

    def _measure_scales(self) -> dict[str, float]:
        """Scale of each key point: robot limb length over the avatar's, straight poses."""
        straight = self.desc.pose_vector(self.desc.straight_pose, self.desc.joint_names)
        robot = self._site_positions(straight)
        rest = smpl.rest_body_offsets_from_pelvis()

        def avatar(name: str) -> np.ndarray:
            return rest[smpl.body_index(name)]

        scales = {}
        for kp in self.desc.key_points:
            if kp.scale is not None:
                scales[kp.name] = kp.scale
            elif kp.anchor_site is not None:
                scales[kp.name] = float(
                    np.linalg.norm(robot[kp.site] - robot[kp.anchor_site])
                    / np.linalg.norm(avatar(kp.body) - avatar(kp.anchor_body)))
            elif kp.scale_from is not None:
                a, b, c, d = kp.scale_from
                scales[kp.name] = float(np.linalg.norm(robot[a] - robot[b])
                                        / np.linalg.norm(avatar(c) - avatar(d)))
            else:
                scales[kp.name] = self.desc.height / 1.7
        return scales

    def reset(self) -> None:
        """Forget the previous frame: the next one is solved from the nominal pose."""
        self._prev_qpos = None
        self._prev_out = None

    # --- per frame ------------------------------------------------------------------------
    def posture_reference(self, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """Nominal pose with the kinematically mapped joints read off the avatar (rad)."""
        ref = self.nominal.copy()
        for i, m in self._mapped:
            idx = [smpl.body_index(b) for b in m.bodies]
            if m.kind == 'twist':
                angle = _twist_angle(quat[idx[0]], quat[idx[1]], np.asarray(m.axis))
            else:
                angle = _bend_angle(pos[idx[0]], pos[idx[1]], pos[idx[2]])
            ref[i] = np.clip(m.offset + m.sign * angle, self.joints.lower[i],
                             self.joints.upper[i])
        return ref

    def _targets(self, pos: np.ndarray, quat: np.ndarray) -> list[tuple]:
        tasks = []
        for kp in self.desc.key_points:
            body = smpl.body_index(kp.body)
            scale = self.scales[kp.name]
            if kp.anchor_site is not None:
                target = scale * (pos[body] - pos[smpl.body_index(kp.anchor_body)])
                anchor = self._site[kp.anchor_site]
            else:
                target = scale * pos[body]
                anchor = None
            rot = _quat_to_mat(quat[body]) if kp.orientation_weight > 0 else None
            tasks.append((kp, self._site[kp.site], anchor, target, rot))
        return tasks

    def _errors(self, tasks) -> tuple[dict, dict]:
        d = self.data
        pos_err, rot_err = {}, {}
        for kp, site, anchor, target, rot in tasks:
            cur = d.site_xpos[site] - (d.site_xpos[anchor] if anchor is not None else 0.0)
            pos_err[kp.name] = float(np.linalg.norm(target - cur))
            if rot is not None:
                rot_err[kp.name] = float(np.linalg.norm(
                    _rotvec(rot @ d.site_xmat[site].reshape(3, 3).T)))
        return pos_err, rot_err

    def retarget(self, body_pos: np.ndarray, body_quat: np.ndarray) -> RetargetResult:
        """Retarget one avatar frame (24 SMPL body poses, world, wxyz) to joint angles."""
        pos, quat = validate_avatar(body_pos, body_quat)
        m, d, cfg = self.model, self.data, self.config
        tasks = self._targets(pos, quat)
        q_ref = self.posture_reference(pos, quat)
        pelvis_kp = next((t for t in tasks if t[2] is None), None)
        if self._prev_qpos is None:
            d.qpos[:] = 0.0
            d.qpos[3] = 1.0
            if pelvis_kp is not None:
                d.qpos[:3] = pelvis_kp[3]
                d.qpos[3:7] = quat[smpl.body_index(pelvis_kp[0].body)]
            d.qpos[self.joints.qpos] = q_ref
            iterations = cfg.first_frame_iterations
            prev = d.qpos.copy()
        else:
            d.qpos[:] = self._prev_qpos
            iterations = cfg.iterations
            prev = self._prev_qpos
        nv = m.nv
        posture_diag = np.zeros(nv)
        posture_diag[self._hinge_dofs] = self._posture_w
        smooth = cfg.smoothness_weight
        to_prev = np.zeros(nv)
        used = 0
        for used in range(1, iterations + 1):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            hess = np.diag(posture_diag + smooth + cfg.damping)
            grad = np.zeros(nv)
            grad[self._hinge_dofs] = self._posture_w * (q_ref - d.qpos[self.joints.qpos])
            mujoco.mj_differentiatePos(m, to_prev, 1.0, d.qpos, prev)
            grad += smooth * to_prev
            for kp, site, anchor, target, rot in tasks:
                mujoco.mj_jacSite(m, d, self._jacp, self._jacr, site)
                cur = d.site_xpos[site]
                if anchor is not None:
                    mujoco.mj_jacSite(m, d, self._jacp_anchor, self._jacr_dummy, anchor)
                    jac = self._jacp - self._jacp_anchor
                    err = target - (cur - d.site_xpos[anchor])
                else:
                    jac = self._jacp
                    err = target - cur
                w = kp.position_weight
                hess += w * jac.T @ jac
                grad += w * jac.T @ err
                if rot is not None:
                    err_r = _rotvec(rot @ d.site_xmat[site].reshape(3, 3).T)
                    w = kp.orientation_weight
                    hess += w * self._jacr.T @ self._jacr
                    grad += w * self._jacr.T @ err_r
            step = np.linalg.solve(hess, grad)
            biggest = np.max(np.abs(step))
            if biggest > cfg.max_step:
                step *= cfg.max_step / biggest
            mujoco.mj_integratePos(m, d.qpos, step, 1.0)
            d.qpos[self.joints.qpos] = np.clip(d.qpos[self.joints.qpos], self.joints.lower,
                                               self.joints.upper)
            if np.linalg.norm(step) < cfg.tolerance:
                break
        mujoco.mj_kinematics(m, d)
        self._prev_qpos = d.qpos.copy()
        pos_err, rot_err = self._errors(tasks)
        out = d.qpos[self.joints.qpos].copy()
        if cfg.output_filter > 0 and self._prev_out is not None:
            out = (1.0 - cfg.output_filter) * out + cfg.output_filter * self._prev_out
        self._prev_out = out
        return RetargetResult(joint_positions=out[self._driven_in_all],
                              base_pos=d.qpos[:3].copy(), base_quat=d.qpos[3:7].copy(),
                              position_errors=pos_err, orientation_errors=rot_err,
                              iterations=used)


class RobotKinematics:
    """Forward kinematics of a description: site positions for given joint angles."""

    def __init__(self, desc: RobotDescription) -> None:
        self.desc = desc
        self.model = build_model(desc, ModelOptions(base='free', gravity=False))
        self.data = mujoco.MjData(self.model)
        self.joints = joint_index(self.model, desc.joints)
        self._site = {s.name: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, s.name)
                      for s in desc.sites}

    def sites(self, joint_positions: dict[str, float] | np.ndarray,
              base_pos: np.ndarray = np.zeros(3),
              base_quat: np.ndarray = np.array([1.0, 0, 0, 0])) -> dict[str, np.ndarray]:
        """Return every site's world position (m) for joint angles (dict or all-joint vector)."""
        d = self.data
        d.qpos[:3], d.qpos[3:7] = base_pos, base_quat
        if isinstance(joint_positions, dict):
            for name, adr in zip(self.joints.names, self.joints.qpos):
                d.qpos[adr] = joint_positions.get(name, 0.0)
        else:
            d.qpos[self.joints.qpos] = joint_positions
        mujoco.mj_kinematics(self.model, d)
        return {n: d.site_xpos[i].copy() for n, i in self._site.items()}
