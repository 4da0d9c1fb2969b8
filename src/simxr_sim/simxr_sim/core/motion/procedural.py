"""
A small, seeded procedural motion generator, so the project runs without mocap data.

Honest and simple: the pelvis follows a smooth path; footprints are laid along it and each
foot stays on its footprint during stance (swing feet travel between footprints on a low
arc); the legs are solved by analytic IK so planted feet do not slide; the pelvis is lowered
where a leg would overstretch; arms and trunk follow sinusoids. No dynamics, no balance.

Kinds: ``stand`` (weight shifts and sway), ``walk`` (gently curving walk), ``turn`` (slow
walk on a tight circle), ``wave`` (standing, one or both hands raised and waving), ``reach``
(standing, reaching forward with a trunk bend), ``squat`` (repeated squats, feet planted),
``step`` (stepping in place with a slow sideways drift).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from simxr_sim.errors import MotionError

from .filters import moving_average, rolling_min
from .ik import solve_leg
from .motion import ground_align, Motion
from .retarget import smpl_rest_positions
from .rotations import mat_to_quat, rot_x, rot_y, rot_z
from ..humanoid import smpl

KINDS = ('stand', 'walk', 'turn', 'wave', 'reach', 'squat', 'step')
B = smpl.body_index


@dataclasses.dataclass(frozen=True)
class ProceduralConfig:
    """
    What to generate.

    Fields:
        kind: one of ``KINDS``.
        duration: seconds (> 0).
        fps: frames per second.
        seed: seeds every random parameter (same seed, same motion).
        height_scale: humanoid size relative to neutral SMPL.

    """

    kind: str = 'walk'
    duration: float = 5.0
    fps: float = 30.0
    seed: int = 0
    height_scale: float = 1.0


@dataclasses.dataclass
class _Plan:
    """Per-frame inputs of the assembly (mutable scratch, internal)."""

    t: np.ndarray
    xy: np.ndarray                    # pelvis ground position (T, 2)
    yaw: np.ndarray                   # heading (T,)
    feet: dict[str, np.ndarray]       # ankle targets (T, 3)
    foot_yaw: dict[str, np.ndarray]   # (T,)
    pelvis_drop: np.ndarray           # (T,) extra lowering (squats), m
    pelvis_roll: np.ndarray
    pelvis_pitch: np.ndarray
    local: dict[str, np.ndarray]      # upper-body local rotations (T, 3, 3)


def _constants(hs: float) -> dict[str, float]:
    off = smpl.OFFSETS * hs
    rest = smpl_rest_positions(hs)
    toe = B('L_Toe')
    # Ankle height with the foot flat: the lower of the ankle and toe box bottoms on z = 0.
    ankle_bottom = smpl.BOX_CENTRES['L_Ankle'][2] - smpl.GEOMS[B('L_Ankle')][1][2]
    toe_bottom = off[toe, 2] / hs + smpl.BOX_CENTRES['L_Toe'][2] - smpl.GEOMS[toe][1][2]
    ankle_z = -min(ankle_bottom, toe_bottom) * hs
    leg = float(np.linalg.norm(off[B('L_Knee')]) + np.linalg.norm(off[B('L_Ankle')]))
    hip_below = -float(off[B('L_Hip'), 2])
    stand = ankle_z - float(rest[B('L_Ankle'), 2])
    return {'ankle_z': ankle_z, 'leg': leg, 'hip_below': hip_below, 'stand': stand,
            'half_width': float(off[B('L_Hip'), 1]) + 0.01 * hs}


def _gait(t: np.ndarray, xy_fn, yaw_fn, period: float, stance: float, lift: float,
          c: dict[str, float]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Ankle targets and foot yaws of an alternating gait along a pelvis path."""
    feet, yaws = {}, {}
    for side, phase, sign in (('L', 0.0, 1.0), ('R', 0.5, -1.0)):
        k0 = int(np.floor(t[0] / period - phase)) - 1
        k1 = int(np.ceil(t[-1] / period - phase)) + 2
        mids = (np.arange(k0, k1 + 1) + phase) * period
        yaw_m = yaw_fn(mids)
        lateral = sign * c['half_width'] * np.stack([-np.sin(yaw_m), np.cos(yaw_m)], -1)
        anchors = xy_fn(mids) + lateral
        pos = np.zeros((len(t), 3))
        fyaw = np.zeros(len(t))
        k = np.clip(np.searchsorted(mids, t, side='right') - 1, 0, len(mids) - 2)
        local_t = (t - mids[k]) / period           # 0 at mid-stance of footprint k
        half = stance / 2.0
        in_stance = local_t <= half
        s = np.clip((local_t - half) / (1.0 - stance), 0.0, 1.0)
        s = np.where(local_t >= 1.0 - half, 1.0, s)
        smooth = s * s * (3 - 2 * s)
        a, b = anchors[k], anchors[k + 1]
        xy = np.where(in_stance[:, None], a, (1 - smooth[:, None]) * a + smooth[:, None] * b)
        z = c['ankle_z'] + np.where(in_stance, 0.0, lift * np.sin(np.pi * s))
        pos[:, :2] = xy
        pos[:, 2] = z
        ya, yb = yaw_m[k], yaw_m[k + 1]
        fyaw[:] = np.where(in_stance, ya, (1 - smooth) * ya + smooth * yb)
        feet[side], yaws[side] = pos, fyaw
    return feet, yaws


def _planted(t: np.ndarray, xy: np.ndarray, yaw: float, c: dict[str, float],
             stance_half: float | None = None) -> tuple[dict, dict]:
    w = stance_half if stance_half is not None else c['half_width']
    feet, yaws = {}, {}
    for side, sign in (('L', 1.0), ('R', -1.0)):
        p = np.zeros((len(t), 3))
        p[:, 0] = xy[0] - sign * w * np.sin(yaw)
        p[:, 1] = xy[1] + sign * w * np.cos(yaw)
        p[:, 2] = c['ankle_z']
        feet[side] = p
        yaws[side] = np.full(len(t), yaw + sign * 0.1)
    return feet, yaws


def _arms_down(t: np.ndarray, swing: np.ndarray | None = None,
               bend: float = 0.25) -> dict[str, np.ndarray]:
    n = len(t)
    s = np.zeros(n) if swing is None else swing
    return {
        'L_Shoulder': rot_y(-s) @ rot_x(np.full(n, -1.25)),
        'R_Shoulder': rot_y(s) @ rot_x(np.full(n, 1.25)),
        'L_Elbow': rot_z(np.full(n, -bend) - 0.3 * np.maximum(-s, 0)),
        'R_Elbow': rot_z(np.full(n, bend) + 0.3 * np.maximum(s, 0)),
    }


def _plan(cfg: ProceduralConfig, rng: np.random.Generator, c: dict[str, float]) -> _Plan:
    t = np.arange(int(round(cfg.duration * cfg.fps)) + 1) / cfg.fps
    n = len(t)
    yaw0 = rng.uniform(-np.pi, np.pi)
    zeros = np.zeros(n)
    plan = _Plan(t, np.zeros((n, 2)), np.full(n, yaw0), {}, {}, zeros.copy(), zeros.copy(),
                 zeros.copy(), {})
    kind = cfg.kind
    if kind in ('walk', 'turn', 'step'):
        speed = {'walk': rng.uniform(0.7, 0.95), 'turn': rng.uniform(0.35, 0.5),
                 'step': 0.0}[kind]
        rate = {'walk': rng.uniform(-0.15, 0.15), 'turn': rng.choice([-1, 1]) *
                rng.uniform(0.6, 0.9), 'step': 0.0}[kind]
        drift = rng.uniform(0.05, 0.1) * rng.choice([-1, 1]) if kind == 'step' else 0.0
        period = rng.uniform(0.95, 1.05)
        wobble = rng.uniform(0.05, 0.15)

        def yaw_fn(tt: np.ndarray) -> np.ndarray:
            return yaw0 + rate * tt + wobble * np.sin(0.5 * tt)

        grid = np.linspace(-3 * period, cfg.duration + 3 * period, 4000)
        gy = yaw_fn(grid)
        vel = np.stack([speed * np.cos(gy) - drift * np.sin(gy),
                        speed * np.sin(gy) + drift * np.cos(gy)], -1)
        gxy = np.concatenate([[[0.0, 0.0]], np.cumsum(
            0.5 * (vel[1:] + vel[:-1]) * np.diff(grid)[:, None], axis=0)])
        gxy -= np.array([np.interp(0.0, grid, gxy[:, 0]), np.interp(0.0, grid, gxy[:, 1])])

        def xy_fn(tt: np.ndarray) -> np.ndarray:
            return np.stack([np.interp(tt, grid, gxy[:, 0]), np.interp(tt, grid, gxy[:, 1])], -1)

        plan.xy, plan.yaw = xy_fn(t), yaw_fn(t)
        lift = 0.1 if kind == 'walk' else 0.08
        plan.feet, plan.foot_yaw = _gait(t, xy_fn, yaw_fn, period, 0.6, lift, c)
        phase = 2 * np.pi * t / period
        plan.yaw = plan.yaw + 0.06 * np.sin(phase) * (speed > 0)
        plan.pelvis_roll = 0.04 * np.sin(phase)
        plan.local.update(_arms_down(t, swing=(0.35 if speed > 0 else 0.1) * np.sin(phase)))
        plan.local['Spine'] = rot_z(-0.05 * np.sin(phase))
    else:
        plan.feet, plan.foot_yaw = _planted(t, plan.xy[0], yaw0, c)
        plan.local.update(_arms_down(t))
        f = rng.uniform(0.15, 0.3)
        phase = 2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)
        sway = rng.uniform(0.02, 0.04) * np.sin(phase)
        plan.xy = plan.xy + sway[:, None] * np.array([-np.sin(yaw0), np.cos(yaw0)])
        plan.pelvis_roll = -0.5 * sway
        plan.local['Head'] = rot_z(0.2 * np.sin(0.7 * phase)) @ rot_y(0.05 * np.sin(phase))
        plan.local['Chest'] = rot_x(0.02 * np.sin(2 * np.pi * 0.25 * t))
        if kind == 'wave':
            both = bool(rng.integers(0, 2))
            left = both or bool(rng.integers(0, 2))
            wave = np.sin(2 * np.pi * rng.uniform(1.2, 2.0) * t)
            up = np.clip(t / 0.8, 0, 1) * np.clip((cfg.duration - t) / 0.8, 0, 1)
            for side, sign in (('L', 1.0), ('R', -1.0)):
                if side == 'L' and not left or side == 'R' and not (both or not left):
                    continue
                # Raise in the frontal plane, turn the upper arm out, flex the elbow up.
                plan.local[f'{side}_Shoulder'] = rot_x(sign * (-1.25 + up * 1.75)) @ rot_y(
                    -sign * up * np.pi / 2)
                plan.local[f'{side}_Elbow'] = rot_z(-sign * (0.25 + up * (0.95 + 0.35 * wave)))
        elif kind == 'reach':
            f_r = rng.uniform(0.25, 0.4)
            reach = 0.5 - 0.5 * np.cos(2 * np.pi * f_r * t)
            side, sign = ('L', 1.0) if rng.integers(0, 2) else ('R', -1.0)
            plan.local[f'{side}_Shoulder'] = (rot_z(-sign * reach * 1.45)
                                              @ rot_x(sign * (-1.25 * (1 - reach) - 0.15 * reach)))
            plan.local[f'{side}_Elbow'] = rot_z(-sign * 0.3 * (1 - reach))
            plan.local['Torso'] = rot_y(0.25 * reach)
            plan.local['Spine'] = rot_y(0.2 * reach)
            plan.pelvis_pitch = 0.1 * reach
        elif kind == 'squat':
            f_s = rng.uniform(0.2, 0.3)
            depth = rng.uniform(0.3, 0.4)
            down = 0.5 - 0.5 * np.cos(2 * np.pi * f_s * t)
            plan.pelvis_drop = depth * down
            plan.xy = plan.xy - (0.12 * down)[:, None] * np.array([np.cos(yaw0), np.sin(yaw0)])
            plan.pelvis_pitch = 0.35 * down
            plan.local['Torso'] = rot_y(0.15 * down)
            for side, sign in (('L', 1.0), ('R', -1.0)):
                plan.local[f'{side}_Shoulder'] = rot_z(-sign * 1.3 * down) @ rot_x(
                    sign * -1.25 * (1 - down))
                plan.local[f'{side}_Elbow'] = rot_z(-sign * 0.25 * (1 - down))
        elif kind != 'stand':
            raise MotionError(f'unknown procedural kind {kind!r}; choose one of {KINDS}')
    return plan


def _pelvis_height(plan: _Plan, c: dict[str, float], fps: float) -> np.ndarray:
    """Pelvis height: standing height minus drops, lowered where a leg would overstretch."""
    reach = 0.97 * c['leg']
    z = np.full(len(plan.t), c['stand'] - 0.01) - plan.pelvis_drop
    for side, sign in (('L', 1.0), ('R', -1.0)):
        hip_xy = plan.xy + sign * (c['half_width'] - 0.01) * np.stack(
            [-np.sin(plan.yaw), np.cos(plan.yaw)], -1)
        horiz = np.linalg.norm(plan.feet[side][:, :2] - hip_xy, axis=-1)
        allowed = plan.feet[side][:, 2] + np.sqrt(np.maximum(reach ** 2 - horiz ** 2, 0.0))
        z = np.minimum(z, allowed + c['hip_below'])
    width = max(1, int(round(0.12 * fps)))
    # a smoothed lower envelope
    return np.minimum(moving_average(rolling_min(z, width), width), z)


def generate(config: ProceduralConfig = ProceduralConfig()) -> Motion:
    """Generate a motion (see the module docstring for the kinds)."""
    if config.kind not in KINDS:
        raise MotionError(f'unknown procedural kind {config.kind!r}; choose one of {KINDS}')
    if not (config.duration > 0 and config.fps > 0 and config.height_scale > 0):
        raise MotionError('duration, fps and height_scale must be positive')
    rng = np.random.default_rng(config.seed)
    c = _constants(config.height_scale)
    plan = _plan(config, rng, c)
    n = len(plan.t)
    pz = _pelvis_height(plan, c, config.fps)
    root = np.concatenate([plan.xy, pz[:, None]], axis=1)
    pelvis_rot = rot_z(plan.yaw) @ rot_x(plan.pelvis_roll) @ rot_y(plan.pelvis_pitch)
    local = np.broadcast_to(np.eye(3), (n, smpl.NUM_BODIES, 3, 3)).copy()
    local[:, 0] = pelvis_rot
    for name, r in plan.local.items():
        local[:, B(name)] = r
    forward = np.stack([np.cos(plan.yaw), np.sin(plan.yaw), np.zeros(n)], -1)
    for side in ('L', 'R'):
        hip, knee, ankle = (B(f'{side}_{j}') for j in ('Hip', 'Knee', 'Ankle'))
        h, k, a = solve_leg(root, pelvis_rot, side, plan.feet[side], forward,
                            rot_z(plan.foot_yaw[side]), config.height_scale)
        local[:, hip], local[:, knee], local[:, ankle] = h, k, a
    source = {'importer': 'procedural', 'kind': config.kind, 'seed': str(config.seed),
              'duration': f'{config.duration:g}'}
    m = Motion(root, mat_to_quat(local), config.fps, name=f'procedural_{config.kind}',
               source=source, height_scale=config.height_scale)
    return ground_align(m)
