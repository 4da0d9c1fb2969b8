"""
Play motions from their first frames to their ends in a batch of environments, as slots.

Each of the env's ``num_envs`` environments is a slot that plays one motion at a time,
longest first; a slot whose motion has ended takes the next waiting one, and a slot with none
left stops stepping. A motion ends at its last frame, where the physics diverged, or once
both the paper's head rule and PHC's mean-body rule have broken (then so has the any-body
rule, and nothing is left to judge).

Before, a batch played ``num_envs`` motions together until the longest of them ended, every
environment stepping all the while: on the 660 Bandai train clips (90,748 frames, one of
1,901) that stepped 4-5 environments for each tick anyone needed. A motion's ticks do not
follow what its slot played before: each environment's physics is its own, and a reset leaves
no trace of the last episode (not even the solver's warm start). Without a network (the
PD-only baseline) its figures are the same bits at any slot count and order (tested). A
network's row can take other last bits at another batch size or position in the batch (its
GEMM blocks; measured on this machine, on one thread too), which the physics can grow: so the
batch always has ``num_envs`` rows, idle slots included, and a reordered motion list moves
the figures by rounding, as it did when the batches were fixed.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Callable, Collection, Optional

import numpy as np
from simxr_eval.core import criteria
from simxr_policy.core.env import ImitationEnv
from simxr_sim.core.humanoid import smpl

Policy = Callable[[np.ndarray], np.ndarray]
_HEAD = smpl.body_index(smpl.HEAD_BODY)


@dataclass
class PlayedMotion:
    """One motion as played: per tick the bodies, the reference and the floor contacts."""

    motion: int                 # index in the env's library
    last: int                   # ticks to the motion's last frame
    sim_pos: np.ndarray         # (last, 24, 3) filled up to ``ticks``
    sim_quat: np.ndarray        # (last, 24, 4)
    contact: np.ndarray         # (last, 24)
    ref_pos: np.ndarray         # (last, 24, 3)
    #: per tick (root position, root quaternion, hinges, reference frame) when recorded
    poses: Optional[list[tuple[np.ndarray, ...]]] = None
    ticks: int = 0
    diverged_at: int = -1       # tick of the first divergence, -1: none
    head_broken: bool = False
    phc_broken: bool = False

    @classmethod
    def start(cls, motion: int, last: int, record: bool) -> 'PlayedMotion':
        """Return an empty play of ``motion`` (``last`` ticks at most)."""
        n = smpl.NUM_BODIES
        return cls(motion, last, np.empty((last, n, 3)), np.empty((last, n, 4)),
                   np.empty((last, n), dtype=bool), np.empty((last, n, 3)),
                   [] if record else None)

    @property
    def ended(self) -> bool:
        """Return whether there is nothing left to play or judge."""
        return self.ticks >= self.last or self.diverged_at >= 0 or \
            (self.head_broken and self.phc_broken)

    def add(self, env: ImitationEnv, slot: int, ref_pos: np.ndarray, diverged: bool,
            head_broken: bool, phc_broken: bool) -> None:
        """Append the tick ``env`` just played in ``slot``."""
        st, t = env.state, self.ticks
        self.sim_pos[t], self.sim_quat[t] = st.body_pos[slot], st.body_quat[slot]
        self.contact[t], self.ref_pos[t] = st.floor_contact[slot], ref_pos
        if self.poses is not None:
            self.poses.append((st.body_pos[slot, 0].copy(), st.body_quat[slot, 0].copy(),
                               st.joint_pos[slot].copy(), env.frame[slot].copy()))
        self.ticks += 1
        if diverged and self.diverged_at < 0:
            self.diverged_at = t
        self.head_broken |= head_broken
        self.phc_broken |= phc_broken


def play_motions(policy: Policy, env: ImitationEnv, motions: list[int],
                 record: Collection[int], finish: Callable[[PlayedMotion], None]) -> None:
    """
    Play ``motions`` (library indices) once each from frame 0 in ``env``'s slots.

    ``finish`` receives each motion as it ends; those in ``record`` keep their poses.
    ``env`` must be built with ``auto_reset=False``.
    """
    if not motions:
        return
    num_frames = [env.tracks[m].num_frames for m in range(len(env.tracks))]
    waiting = deque(sorted(motions, key=lambda m: -num_frames[m]))
    playing: dict[int, PlayedMotion] = {}

    def start(slots: list[int]) -> list[int]:
        """Give ``slots`` the next motions; return the slots whose motion has ticks."""
        taken = [waiting.popleft() for _ in slots]
        env.reset(np.array(slots), np.array(taken), np.zeros(len(slots), dtype=np.int64))
        for slot, m in zip(slots, taken):
            playing[slot] = PlayedMotion.start(m, num_frames[m] - 1, m in record)
        for slot in [s for s in slots if playing[s].ended]:  # a one-frame motion
            finish(playing.pop(slot))
        return [s for s in slots if s in playing]

    # Idle slots hold a motion too (the env's arrays need one) but never step.
    env.reset(np.arange(env.num_envs), np.full(env.num_envs, waiting[0]),
              np.zeros(env.num_envs, dtype=np.int64))
    start(list(range(min(env.num_envs, len(waiting)))))
    env.state = env.physics.read_state()
    obs = env.observe()
    while playing:
        slots = np.array(sorted(playing))
        obs = env.step(policy(obs), rng=None, env_ids=slots).obs
        ref = env.reference(env.frame).pos
        head = criteria.broken(criteria.HEAD, sim_head=env.state.body_pos[:, _HEAD],
                               headset=ref[:, _HEAD])
        phc = criteria.broken(criteria.PHC, sim_pos=env.state.body_pos, ref_pos=ref)
        diverged = env.physics.last_reasons
        ended = []
        for slot in slots.tolist():
            played = playing[slot]
            played.add(env, slot, ref[slot], slot in diverged, bool(head[slot]),
                       bool(phc[slot]))
            if played.ended:
                finish(playing.pop(slot))
                ended.append(slot)
        refilled = start(ended[:len(waiting)]) if waiting and ended else []
        if refilled:
            env.state = env.physics.read_state()
            obs[refilled] = env.observe(np.array(refilled))
