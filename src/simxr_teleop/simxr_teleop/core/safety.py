"""
The teleop safety layer: every command to the robot passes through it.

A pure state machine driven by explicit times (seconds, monotonic) so that it is tested
without ROS. Each part is on by default:

- position limits: the goal is clamped into each joint's range, less a margin;
- velocity and acceleration limits: a rate limiter moves the command towards the goal with
  bounded velocity and acceleration, braking so that it does not overshoot;
- deadman: no fresh operator data (avatar state, and headset data where required) within a
  timeout -> hold the last command; still none after a while -> move slowly to a safe pose;
- latched e-stop: no command at all until it is cleared explicitly;
- avatar-fall detection: the avatar reports a fall or its head drops below a height -> hold
  and alert; tracking resumes (through a ramp) once it has stood for a while;
- ramp-in: on activation (and after every hold) the command blends from the robot's current
  pose to the live target at a reduced speed;
- dry run: everything is computed, nothing is sent.

Every intervention is counted by reason and reported as an event with a message.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
import enum
import math
from typing import Optional

import numpy as np

from simxr_teleop.errors import TeleopError


class Mode(enum.Enum):
    """What the layer does with the target."""

    INACTIVE = 'inactive'     # not activated: sends nothing
    RAMP_IN = 'ramp_in'       # blending from the robot's pose to the target
    TRACKING = 'tracking'     # following the target
    HOLD = 'hold'             # deadman or avatar fall: holding the last command
    SAFE_POSE = 'safe_pose'   # deadman for long: moving to the safe pose
    ESTOP = 'estop'           # latched emergency stop: sends nothing


class Reason(enum.Enum):
    """Why the layer intervened (the keys of the intervention counters)."""

    POSITION_CLAMP = 'position_clamp'
    VELOCITY_CLAMP = 'velocity_clamp'
    ACCELERATION_CLAMP = 'acceleration_clamp'
    DEADMAN_HOLD = 'deadman_hold'
    DEADMAN_SAFE_POSE = 'deadman_safe_pose'
    ESTOP = 'estop'
    AVATAR_FALL = 'avatar_fall'
    RAMP_IN = 'ramp_in'
    REJECTED_INPUT = 'rejected_input'
    DRY_RUN = 'dry_run'


# Interventions that happen every cycle while active (counted per cycle, not logged each).
CONTINUOUS = (Reason.POSITION_CLAMP, Reason.VELOCITY_CLAMP, Reason.ACCELERATION_CLAMP,
              Reason.DRY_RUN)
# Lasting interventions, most severe first: the order a status names those in force.
SEVERITY = (Reason.ESTOP, Reason.AVATAR_FALL, Reason.DEADMAN_SAFE_POSE, Reason.DEADMAN_HOLD,
            Reason.RAMP_IN)


@dataclass(frozen=True)
class SafetyConfig:
    """Safety settings (rad, rad/s, rad/s^2, s, m); every check is on by default."""

    position_limits: bool = True
    position_margin: float = 0.02       # rad kept clear of each end of a joint's range
    velocity_limits: bool = True
    velocity_scale: float = 0.5         # fraction of each joint's rated velocity
    max_velocity: float = 6.0           # rad/s cap on every joint
    acceleration_limits: bool = True
    max_acceleration: float = 60.0      # rad/s^2 on every joint
    deadman: bool = True
    deadman_timeout: float = 0.25       # s without fresh operator data -> hold
    safe_pose_after: float = 2.0        # s of deadman hold -> move to the safe pose
    safe_pose_velocity_scale: float = 0.25  # fraction of the velocity limit to the safe pose
    estop: bool = True                  # the latched e-stop (topic and services)
    fall_detection: bool = True
    min_head_height: float = 0.8        # m; avatar head below it counts as a fall
    fall_recovery: float = 1.0          # s standing again before tracking resumes
    ramp_in: bool = True
    ramp_duration: float = 2.0          # s of blending from the robot's pose
    ramp_velocity_scale: float = 0.3    # fraction of the velocity limit while ramping
    ramp_tolerance: float = 0.03        # rad; ramp ends when this close to the target
    reject_invalid: bool = True         # NaN/Inf or malformed input is refused
    dry_run: bool = False               # compute and log, send nothing

    def __post_init__(self) -> None:
        """Check ranges (TeleopError)."""
        for name in ('position_margin', 'velocity_scale', 'max_velocity', 'max_acceleration',
                     'deadman_timeout', 'safe_pose_after', 'safe_pose_velocity_scale',
                     'ramp_duration', 'ramp_velocity_scale', 'ramp_tolerance',
                     'fall_recovery'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise TeleopError(f'safety.{name} must be a finite number >= 0, got {value!r}')
        for name in ('velocity_scale', 'max_velocity', 'max_acceleration', 'deadman_timeout'):
            if getattr(self, name) <= 0:
                raise TeleopError(f'safety.{name} must be > 0')


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits of the commanded joints (rad, rad/s)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray


@dataclass
class Command:
    """What one cycle produced: send ``positions``/``velocities`` only if ``send``."""

    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    mode: Mode
    send: bool
    events: list = field(default_factory=list)   # (Reason, message) of new interventions
    clamped: tuple = ()                          # continuous reasons active this cycle


class SafetyLayer:
    """The safety state machine of one bridge (see the module docstring)."""

    def __init__(self, config: SafetyConfig, limits: JointLimits, safe_pose: np.ndarray,
                 dt: float) -> None:
        if dt <= 0:
            raise TeleopError(f'the command period must be > 0 s, got {dt}')
        self.config = config
        self.dt = float(dt)
        n = len(limits.lower)
        margin = config.position_margin if config.position_limits else 0.0
        self.lower = np.asarray(limits.lower, dtype=float) + margin
        self.upper = np.asarray(limits.upper, dtype=float) - margin
        if np.any(self.lower >= self.upper):
            raise TeleopError('safety.position_margin leaves an empty range on some joint')
        rated = np.asarray(limits.velocity, dtype=float) * config.velocity_scale
        self.max_velocity = np.minimum(rated, config.max_velocity)
        self.safe_pose = np.clip(np.asarray(safe_pose, dtype=float), self.lower, self.upper)
        self.counts: Counter = Counter()
        self.mode = Mode.INACTIVE
        self.last_reason = ''
        self._messages: dict[Reason, str] = {}   # the latest message of each reason
        self._stale_hold = False                  # the current hold is the deadman's
        self.q = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.hard_lower = np.asarray(limits.lower, dtype=float)
        self.hard_upper = np.asarray(limits.upper, dtype=float)
        self._active = False
        self._estopped = False
        self._fresh: dict[str, float] = {}
        self._required: set[str] = {'avatar'}
        self._fall_since: Optional[float] = None
        self._stood_since: Optional[float] = None
        self._hold_since: Optional[float] = None
        self._ramp_start_q = np.zeros(n)
        self._ramp_start_t = 0.0
        self._events: list = []

    # --- inputs -----------------------------------------------------------------------------
    def require(self, source: str) -> None:
        """Make the deadman watch another operator input (e.g. ``'headset'``)."""
        self._required.add(source)

    def feed(self, now: float, source: str = 'avatar') -> None:
        """Record fresh, valid data from an operator input."""
        self._fresh[source] = now

    def observe_avatar(self, now: float, fallen: bool, head_height: float) -> None:
        """Record a valid avatar state: freshness and the fall checks."""
        self.feed(now, 'avatar')
        if not self.config.fall_detection:
            return
        down = bool(fallen) or head_height < self.config.min_head_height
        if down:
            self._stood_since = None
            if self._fall_since is None:
                self._fall_since = now
                why = ('the avatar reports a fall' if fallen else
                       f'the avatar head is at {head_height:.2f} m, below '
                       f'{self.config.min_head_height:.2f} m')
                self._event(Reason.AVATAR_FALL, f'{why}: holding, the robot does not follow')
        elif self._fall_since is not None:
            if self._stood_since is None:
                self._stood_since = now
            if now - self._stood_since >= self.config.fall_recovery:
                self._fall_since = None
                self._stood_since = None

    def reject(self, why: str) -> None:
        """Count an input refused as invalid (it does not refresh the deadman)."""
        self._event(Reason.REJECTED_INPUT, f'rejected operator input: {why}')

    def press_estop(self, why: str) -> None:
        """Latch the e-stop: nothing is sent until ``clear_estop``."""
        if not self.config.estop:
            return
        if not self._estopped:
            self._event(Reason.ESTOP, f'e-stop: {why}; nothing is sent until it is cleared')
        self._estopped = True
        self.mode = Mode.ESTOP

    def clear_estop(self, now: float, current: Optional[np.ndarray]) -> bool:
        """Clear a latched e-stop; commanding resumes with a ramp from ``current``."""
        if not self._estopped:
            return False
        self._estopped = False
        self.mode = Mode.INACTIVE if self.mode is Mode.INACTIVE else Mode.RAMP_IN
        if self._active:
            self._start_ramp(now, current if current is not None else self.q, from_rest=True)
        return True

    @property
    def avatar_down(self) -> bool:
        """Return True while the avatar counts as fallen (until it has stood for fall_recovery)."""
        return self._fall_since is not None

    def reasons_in_force(self) -> list[tuple[Reason, str]]:
        """
        Return the lasting interventions in force now, most severe first (``SEVERITY``).

        Each comes with its latest message: the e-stop stays first while latched, whatever
        happened after it (an avatar fall, a deadman hold), unlike ``last_reason``.
        """
        held = {Reason.ESTOP: self._estopped,
                Reason.AVATAR_FALL: self.avatar_down,
                Reason.DEADMAN_SAFE_POSE: self.mode is Mode.SAFE_POSE,
                Reason.DEADMAN_HOLD: self.mode is Mode.HOLD and self._stale_hold,
                Reason.RAMP_IN: self.mode is Mode.RAMP_IN}
        return [(r, self._messages[r]) for r in SEVERITY if held[r] and r in self._messages]

    def take_events(self) -> list:
        """Return and forget the interventions recorded since the last call."""
        events, self._events = self._events, []
        return events

    @property
    def estopped(self) -> bool:
        """Return True while the e-stop is latched."""
        return self._estopped

    # --- activation -----------------------------------------------------------------------
    def activate(self, now: float, current: np.ndarray) -> None:
        """Start commanding from the robot's measured pose ``current``."""
        current = np.asarray(current, dtype=float)
        if current.shape != self.q.shape or not np.all(np.isfinite(current)):
            raise TeleopError(f'the robot pose must be {self.q.shape[0]} finite angles')
        self._active = True
        self.q, self.v = current.copy(), np.zeros_like(current)
        self._hold_since = None
        if self._estopped:
            self.mode = Mode.ESTOP
            return
        self._start_ramp(now, current, from_rest=True)

    def deactivate(self) -> None:
        """Stop commanding (the e-stop stays latched if it was)."""
        self._active = False
        self.mode = Mode.ESTOP if self._estopped else Mode.INACTIVE

    def _start_ramp(self, now: float, current: np.ndarray, from_rest: bool = False) -> None:
        self.q = np.asarray(current, dtype=float).copy()
        if from_rest:   # a measured pose: the robot is taken to be at rest
            self.v = np.zeros_like(self.q)
        self._ramp_start_q = self.q.copy()
        self._ramp_start_t = now
        if self.config.ramp_in:
            self.mode = Mode.RAMP_IN
            self._event(Reason.RAMP_IN, f'ramping in over {self.config.ramp_duration:g} s at '
                        f'{self.config.ramp_velocity_scale:g} of the velocity limit')
        else:
            self.mode = Mode.TRACKING

    # --- the cycle --------------------------------------------------------------------------
    def _event(self, reason: Reason, message: str) -> None:
        self.counts[reason.value] += 1
        self.last_reason = message
        self._messages[reason] = message
        self._events.append((reason, message))

    def stale(self, now: float) -> bool:
        """Whether a required operator input has had no fresh data for the deadman timeout."""
        if not self.config.deadman:
            return False
        return any(now - self._fresh.get(s, -math.inf) > self.config.deadman_timeout
                   for s in self._required)

    def step(self, now: float, target: Optional[np.ndarray]) -> Command:
        """Run one command cycle at time ``now`` towards ``target`` (None: no target yet)."""
        cfg = self.config
        clamped: list = []
        if not self._active or self._estopped:
            return self._finish(send=False, clamped=clamped)
        # Deadman and fall decide the goal; recovering from either ramps in again.
        stale = self.stale(now)
        self._stale_hold = stale
        fallen = cfg.fall_detection and self._fall_since is not None
        if stale or fallen or target is None:
            if self.mode not in (Mode.HOLD, Mode.SAFE_POSE):
                self._hold_since = now
                self.mode = Mode.HOLD
                if stale:
                    self._event(Reason.DEADMAN_HOLD,
                                f'no fresh operator data for {cfg.deadman_timeout:g} s: '
                                'holding')
            if (stale and self.mode is Mode.HOLD
                    and now - self._hold_since >= cfg.safe_pose_after):
                self.mode = Mode.SAFE_POSE
                self._event(Reason.DEADMAN_SAFE_POSE, 'operator data still missing after '
                            f'{cfg.safe_pose_after:g} s: moving to the safe pose')
            if self.mode is Mode.SAFE_POSE:
                goal, vmax = self.safe_pose, self.max_velocity * cfg.safe_pose_velocity_scale
            else:
                goal, vmax = self.q, self.max_velocity   # brake to a stop and hold
        else:
            if self.mode in (Mode.HOLD, Mode.SAFE_POSE):
                self._start_ramp(now, self.q)
            goal = np.asarray(target, dtype=float)
            vmax = self.max_velocity
            if self.mode is Mode.RAMP_IN:
                alpha = min(1.0, (now - self._ramp_start_t) / max(cfg.ramp_duration, 1e-9))
                alpha = alpha * alpha * (3.0 - 2.0 * alpha)   # smoothstep
                goal = self._ramp_start_q + alpha * (goal - self._ramp_start_q)
                vmax = self.max_velocity * cfg.ramp_velocity_scale
                if alpha >= 1.0 and np.max(np.abs(goal - self.q)) < cfg.ramp_tolerance:
                    self.mode = Mode.TRACKING
        if cfg.position_limits:
            limited = np.clip(goal, self.lower, self.upper)
            if np.any(limited != goal):
                clamped.append(Reason.POSITION_CLAMP)
            goal = limited
        self._limit(goal, vmax, clamped)
        return self._finish(send=not cfg.dry_run, clamped=clamped)

    def _limit(self, goal: np.ndarray, vmax: np.ndarray, clamped: list) -> None:
        cfg, dt = self.config, self.dt
        err = goal - self.q
        v_des = err / dt
        if cfg.velocity_limits:
            if np.any(np.abs(v_des) > vmax + 1e-12):
                clamped.append(Reason.VELOCITY_CLAMP)
            v_des = np.clip(v_des, -vmax, vmax)
        if cfg.acceleration_limits:
            amax = cfg.max_acceleration
            # Braking: from its velocity the command must still be able to stop at the goal.
            brake = np.sqrt(2.0 * amax * np.abs(err))
            v_des = np.sign(v_des) * np.minimum(np.abs(v_des), brake)
            dv = v_des - self.v
            if np.any(np.abs(dv) > amax * dt + 1e-12):
                clamped.append(Reason.ACCELERATION_CLAMP)
            # Between the old velocity and v_des: within both limits.
            v_new = self.v + np.clip(dv, -amax * dt, amax * dt)
        else:
            v_new = v_des
        q_new = self.q + v_new * dt
        if cfg.position_limits:
            # Never outside the joint's range (a pose already outside only moves inwards).
            q_new = np.clip(q_new, np.minimum(self.q, self.hard_lower),
                            np.maximum(self.q, self.hard_upper))
        v_new = (q_new - self.q) / dt
        self.a = (v_new - self.v) / dt
        self.v = v_new
        self.q = q_new

    def _finish(self, send: bool, clamped: list) -> Command:
        if not send and self._active and not self._estopped and self.config.dry_run:
            clamped.append(Reason.DRY_RUN)
        for reason in clamped:
            self.counts[reason.value] += 1
        events = self.take_events()
        sending = send and self._active and not self._estopped
        acc = self.a.copy() if sending or self.config.dry_run else np.zeros_like(self.a)
        self.a = np.zeros_like(self.a)
        return Command(positions=self.q.copy(), velocities=self.v.copy(), accelerations=acc,
                       mode=self.mode, send=sending, events=events, clamped=tuple(clamped))
