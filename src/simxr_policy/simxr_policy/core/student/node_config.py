"""Settings of the student policy node (ROS parameters of the same names)."""

from __future__ import annotations

from dataclasses import dataclass

from simxr_policy.core.student.gate import GateConfig, TRIGGERS
from simxr_policy.errors import PolicyConfigError

BACKENDS = ('torch', 'onnx')
#: Most frames a lockstep player may send ahead: what the gate keeps waiting, less the
#: starting frame and the one being answered, so a full window never drops a frame. (The
#: replay's observation QoS, ``simxr_ros.qos.OBSERVATION_DEPTH``, holds at least as many;
#: tested.)
MAX_LOCKSTEP_WINDOW = GateConfig().max_queued - 2


@dataclass(frozen=True)
class StudentNodeConfig:
    """
    The student node.

    Fields:
        policy: a shipped student (quest2, aria, headset_only) or a checkpoint path.
        mode: 'lockstep' (each observation answers one tick, in order) or 'realtime' (the
            newest fresh observation answers each state).
        stale_after_s: realtime: inputs older than this stop the commands (s).
        realtime_trigger: realtime: 'observation' (act on each observation with the newest
            state, so a frame waits for no sim tick) or 'state' (act on each state; a frame
            waits up to a control period); see ``core.student.gate``.
        observation_depth: queue depth of the observation subscription; 0: 1 in real time
            (only the newest matters; a deeper queue serves old frames first whenever the
            node falls behind: 10 deep is up to 0.33 s at 30 Hz), and in lockstep
            ``simxr_ros.qos.observation_qos(replay=True)``: 10 deep and transient local, so
            frames sent before the subscription matched still come (the ingestion must run
            with ``reliable: true``, as the evaluation graphs do).
        backend: 'torch' or 'onnx' (ONNX Runtime, the exported network).
        ack_topic: lockstep: the frames asked of a bag player in lockstep, in all, as an
            std_msgs/UInt64 (the player's cumulative credits: its lockstep_ack_type must be
            std_msgs/msg/UInt64); '' : none.
        lockstep_window: lockstep: frames the player may send ahead of the one the next tick
            needs (1 to ``MAX_LOCKSTEP_WINDOW``). 1 makes the replay wait for each frame to
            travel player -> ingestion -> student; more takes that trip off the sim <->
            student loop. The answers do not change: each frame answers one tick, in order.
        threads: CPU threads of the network.
        checkpoint_topic: follow a training node's announcements (simxr_msgs/
            PolicyCheckpoint) on this topic: each announced student is loaded in the
            background and swapped in between two ticks; '' : keep ``policy``.

    """

    policy: str = 'quest2'
    mode: str = 'lockstep'
    stale_after_s: float = 0.1
    realtime_trigger: str = 'observation'
    observation_depth: int = 0
    backend: str = 'torch'
    ack_topic: str = '/bag_player/ack'
    lockstep_window: int = 4
    threads: int = 1
    checkpoint_topic: str = ''

    def __post_init__(self) -> None:
        """Check the backend and the thread count."""
        if self.backend not in BACKENDS:
            raise PolicyConfigError(f'backend = {self.backend!r}: use torch or onnx')
        if not 1 <= self.lockstep_window <= MAX_LOCKSTEP_WINDOW:
            raise PolicyConfigError(f'lockstep_window = {self.lockstep_window}: use 1 to '
                                    f'{MAX_LOCKSTEP_WINDOW} (frames sent ahead)')
        if self.threads < 1 or self.observation_depth < 0:
            raise PolicyConfigError('threads must be >= 1 and observation_depth >= 0')
        if self.realtime_trigger not in TRIGGERS:
            raise PolicyConfigError(f'realtime_trigger = {self.realtime_trigger!r}: use '
                                    f'{" or ".join(TRIGGERS)}')
