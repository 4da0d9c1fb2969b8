"""
The teleop bridge's computation, without ROS: avatar state in, safe joint commands out.

``TeleopCore`` retargets each valid avatar frame (``core.retarget``), feeds the safety layer
(``core.safety``) and runs one command cycle per call of ``cycle``; it keeps the statistics
the node reports (retargeting cost, latency from avatar state to command, key-point errors).
Times are seconds on one monotonic clock chosen by the caller.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
import math
import time
from typing import Optional, Sequence

import numpy as np
from simxr_sim.core.humanoid import smpl

from simxr_teleop.core.retarget import RetargetConfig, Retargeter, RetargetResult
from simxr_teleop.core.robot import load_description
from simxr_teleop.core.safety import Command, JointLimits, SafetyConfig, SafetyLayer
from simxr_teleop.errors import RetargetError, TeleopError

HEAD = smpl.body_index(smpl.HEAD_BODY)


@dataclass(frozen=True)
class BridgeConfig:
    """Settings of one bridge."""

    robot: str = 'g1_23dof'        # shipped description name or a .yaml path
    rate_hz: float = 50.0          # command rate
    lookahead: float = 0.0         # s added to each point's time_from_start beyond 1/rate
    require_headset: bool = False  # the deadman also watches the headset stream
    retarget: RetargetConfig = field(default_factory=RetargetConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)

    def __post_init__(self) -> None:
        """Check ranges (TeleopError)."""
        if not (math.isfinite(self.rate_hz) and 1.0 <= self.rate_hz <= 1000.0):
            raise TeleopError(f'rate_hz must be in [1, 1000], got {self.rate_hz}')
        if not (math.isfinite(self.lookahead) and self.lookahead >= 0):
            raise TeleopError(f'lookahead must be >= 0 s, got {self.lookahead}')


@dataclass
class BridgeStats:
    """Counters and recent timings of a bridge."""

    states: int = 0
    states_rejected: int = 0
    commands_sent: int = 0
    cycles: int = 0
    #: Cycles that started over half a deadman timeout after the one before: the bridge
    #: itself was starved (CPU), and its deadman cannot tell operator data waiting unread in
    #: its queue from none, so a hold then is the bridge's own stall, not the operator's.
    stalled_cycles: int = 0
    #: Accepted avatar states that ended a period without fresh operator data (the first
    #: one, one received late or not sent in time, one after refused states): each such
    #: period can cause a deadman hold.
    late_states: int = 0
    retarget_ms: deque = field(default_factory=lambda: deque(maxlen=500))
    latency_ms: deque = field(default_factory=lambda: deque(maxlen=500))
    key_point_mm: deque = field(default_factory=lambda: deque(maxlen=500))


class TeleopCore:
    """Retargeting + safety of one bridge."""

    def __init__(self, config: BridgeConfig) -> None:
        self.config = config
        self.desc = load_description(config.robot)
        self.retargeter = Retargeter(self.desc, config.retarget)
        driven = self.desc.driven()
        self.joint_names = tuple(j.name for j in driven)
        self.limits = JointLimits(lower=np.array([j.lower for j in driven]),
                                  upper=np.array([j.upper for j in driven]),
                                  velocity=np.array([j.velocity for j in driven]))
        self.dt = 1.0 / config.rate_hz
        safe = self.desc.pose_vector(self.desc.safe_pose, self.joint_names)
        self.safety = SafetyLayer(config.safety, self.limits, safe, self.dt)
        if config.require_headset:
            self.safety.require('headset')
        self.stats = BridgeStats()
        self._last_cycle: Optional[float] = None   # when the last cycle started (s)
        self.target: Optional[np.ndarray] = None
        self.last_result: Optional[RetargetResult] = None
        self.robot_pose: Optional[np.ndarray] = None
        self._target_received: Optional[float] = None

    # --- inputs -----------------------------------------------------------------------------
    def on_avatar(self, now: float, body_pos, body_quat, fallen: bool) -> Optional[str]:
        """Take one avatar state (SMPL order, world, wxyz); return why it was refused, if."""
        self.stats.states += 1
        start = time.perf_counter()
        try:
            if len(body_pos) != smpl.NUM_BODIES:
                raise RetargetError(f'the state has {len(body_pos)} bodies; the SMPL avatar '
                                    f'has {smpl.NUM_BODIES}')
            result = self.retargeter.retarget(body_pos, body_quat)
        except RetargetError as exc:
            self.stats.states_rejected += 1
            self.safety.reject(str(exc))
            return str(exc)
        self.stats.retarget_ms.append(1e3 * (time.perf_counter() - start))
        errors = result.position_errors
        self.stats.key_point_mm.append(1e3 * float(np.mean(list(errors.values()))))
        self.last_result = result
        self.target = result.joint_positions
        self._target_received = now
        if self.safety.stale(now):
            self.stats.late_states += 1
        self.safety.observe_avatar(now, fallen, float(np.asarray(body_pos)[HEAD][2]))
        return None

    def on_headset(self, now: float) -> None:
        """Record a fresh headset observation (for the deadman)."""
        self.safety.feed(now, 'headset')

    def on_robot_state(self, names: Sequence[str], positions: Sequence[float]) -> bool:
        """Record the robot's measured pose; False if it lacks a driven joint."""
        index = {n: i for i, n in enumerate(names)}
        if any(n not in index for n in self.joint_names) or len(positions) != len(names):
            return False
        pose = np.array([positions[index[n]] for n in self.joint_names], dtype=float)
        if not np.all(np.isfinite(pose)):
            return False
        self.robot_pose = pose
        return True

    # --- lifecycle --------------------------------------------------------------------------
    def activate(self, now: float) -> None:
        """Start commanding from the robot's measured pose (TeleopError if none yet)."""
        if self.robot_pose is None:
            raise TeleopError('no joint state of the robot has arrived, so the ramp-in has '
                              'no start; check that the robot publishes its joint states')
        self.safety.activate(now, self.robot_pose)

    def deactivate(self) -> None:
        """Stop commanding."""
        self.safety.deactivate()

    def cycle(self, now: float) -> Command:
        """Run one command cycle."""
        self.stats.cycles += 1
        if self._last_cycle is not None and \
                now - self._last_cycle > 0.5 * self.config.safety.deadman_timeout:
            self.stats.stalled_cycles += 1
        self._last_cycle = now
        command = self.safety.step(now, self.target)
        if command.send:
            self.stats.commands_sent += 1
        if self._target_received is not None and (command.send or self.config.safety.dry_run):
            self.stats.latency_ms.append(1e3 * (now - self._target_received))
            self._target_received = None
        return command

    @property
    def point_time(self) -> float:
        """time_from_start of each commanded point (s)."""
        return self.dt + self.config.lookahead
