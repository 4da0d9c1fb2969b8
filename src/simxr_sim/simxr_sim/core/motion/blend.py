"""
Clips blended into one another: the long motions a live headset stream looks like.

``blend(a, b)`` moves ``b`` on the ground so that its first frame stands where ``a`` is,
``blend_s`` before ``a``'s end, facing the same way (a rotation about Z and a horizontal
shift: heights are kept, both clips stand on the same floor), then cross-fades the two over
those ``blend_s``: the local joint rotations are slerped and the root position is
interpolated, with a smoothstep weight so that neither clip's velocity jumps at the seams.
``chain(clips, seconds)`` folds ``blend`` over the clips and cuts the result to ``seconds``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from simxr_sim.errors import MotionError

from .motion import Motion, resample
from .rotations import heading_yaw, quat_mul, quat_slerp, quat_to_mat, rot_z


@dataclass(frozen=True)
class BlendConfig:
    """
    How two clips are joined.

    Fields:
        blend_s: length of the cross-fade (s); clips shorter than it are blended over what
            they have (at least one frame is kept of each).

    """

    blend_s: float = 0.5

    def __post_init__(self) -> None:
        """Check the length."""
        if not (np.isfinite(self.blend_s) and self.blend_s > 0):
            raise MotionError(f'BlendConfig.blend_s = {self.blend_s!r}: give a positive '
                              'number of seconds')


def root_heading(root_quat: np.ndarray) -> np.ndarray:
    """Return the yaw (rad) of the root's forward (x) axis projected on the floor."""
    return heading_yaw(quat_to_mat(np.asarray(root_quat, dtype=np.float64)))


def place(motion: Motion, xy: np.ndarray, yaw: float) -> Motion:
    """Return ``motion`` turned about Z and shifted: frame 0 at ``xy`` (m), facing ``yaw``."""
    turn = float(yaw - root_heading(motion.local_quats[0, 0]))
    rz = rot_z(np.array(turn))
    start = motion.root_trans[0] * np.array([1.0, 1.0, 0.0])
    trans = (motion.root_trans - start) @ rz.T + np.array([xy[0], xy[1], 0.0])
    q_turn = np.array([np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)])
    quats = np.array(motion.local_quats)
    quats[:, 0] = quat_mul(np.broadcast_to(q_turn, quats[:, 0].shape), quats[:, 0])
    return replace(motion, root_trans=trans, local_quats=quats)


def blend(a: Motion, b: Motion, config: BlendConfig = BlendConfig()) -> Motion:
    """Return ``a`` followed by ``b``, cross-faded over ``config.blend_s`` (see the module)."""
    if abs(a.height_scale - b.height_scale) > 1e-9:
        raise MotionError(f'motions {a.name!r} and {b.name!r} are of different body sizes '
                          f'({a.height_scale:g}, {b.height_scale:g}); blend clips of one body')
    if abs(a.fps - b.fps) > 1e-9:
        b = resample(b, a.fps)
    k = int(min(round(config.blend_s * a.fps), a.num_frames - 1, b.num_frames - 1))
    seam = a.num_frames - max(k, 0)
    b = place(b, a.root_trans[seam - 1 if k == 0 else seam],
              float(root_heading(a.local_quats[seam - 1 if k == 0 else seam, 0])))
    if k <= 0:
        trans = np.concatenate([a.root_trans, b.root_trans[1:]])
        quats = np.concatenate([a.local_quats, b.local_quats[1:]])
    else:
        u = (np.arange(k) + 1.0) / (k + 1.0)
        w = u * u * (3.0 - 2.0 * u)  # smoothstep: zero slope at both ends
        mixed_t = (1 - w)[:, None] * a.root_trans[seam:] + w[:, None] * b.root_trans[:k]
        mixed_q = quat_slerp(a.local_quats[seam:], b.local_quats[:k], w[:, None, None])
        trans = np.concatenate([a.root_trans[:seam], mixed_t, b.root_trans[k:]])
        quats = np.concatenate([a.local_quats[:seam], mixed_q, b.local_quats[k:]])
    return replace(a, root_trans=trans, local_quats=quats, name=f'{a.name}+{b.name}',
                   source={'blend': f'{a.name} -> {b.name}', 'blend_s': f'{config.blend_s:g}'})


def chain(clips: Sequence[Motion], seconds: float, name: str = '',
          config: BlendConfig = BlendConfig()) -> Motion:
    """
    Return the clips blended one into the next, in order, cycling, cut to ``seconds``.

    MotionError when no clip is given or ``seconds`` is not positive.
    """
    if not clips:
        raise MotionError('a chain needs at least one clip')
    if not (np.isfinite(seconds) and seconds > 0):
        raise MotionError(f'a chain of {seconds!r} s: give a positive number of seconds')
    out, i = clips[0], 1
    while out.duration < seconds:
        nxt = clips[i % len(clips)]
        if nxt.num_frames < 2 and len(clips) == 1:
            raise MotionError(f'clip {nxt.name!r} has one frame; a chain cannot grow from it')
        out = blend(out, nxt, config)
        i += 1
    used = [clips[j % len(clips)].name for j in range(i)]
    return replace(out.frames(0, int(round(seconds * out.fps)) + 1),
                   name=name or f'chain of {len(used)} clips',
                   source={'chain': ', '.join(used), 'blend_s': f'{config.blend_s:g}',
                           'seconds': f'{seconds:g}'})
