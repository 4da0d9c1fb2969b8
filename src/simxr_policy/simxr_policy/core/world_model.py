"""
A learned, differentiable model of the humanoid's physics over one control tick (SuperTrack).

Fussell et al. (SIGGRAPH Asia 2021) train a motion-tracking policy by back-propagating a
tracking loss through a *learned* world model instead of estimating a policy gradient from
rewards (PPO). This module is that world model for this project's humanoid:

- **State** (``SimState``): what ``BatchPhysics.read_state`` gives per body (position,
  rotation, linear and angular velocity, world frame) and per hinge (angle, velocity).
- **Prediction**: an MLP reads the state in the humanoid's heading frame (the imitator's own
  proprioception, ``observations.proprioception``), the hinge angles and velocities and the
  PD targets' offsets from the angles; it outputs what the tick changes, in the heading
  frame, normalized by running statistics of the changes it has seen: every velocity's
  change, and every body's displacement and turn (a rotation vector) and hinge's travel.
- **Integration**: velocities get their change, positions their displacement, rotations
  their turn (Rodrigues' formula), all turned back to the world frame. The displacement is
  predicted, not integrated from the velocities: over a 1/30 s tick of 8 physics steps the
  mean of the old and new velocity misses a fast hand's travel by up to 2 cm (measured in
  the tests), an error no velocity prediction could remove. Everything is torch, so a
  rollout of many ticks stays differentiable with respect to the PD targets.

It is trained on real transitions of the simulator by unrolling it over a window of ticks
from a real state with the real targets and penalizing the distance of the predicted states
to the real ones (``rollout_loss``); ``core/supertrack.py`` trains it and the policy.
"""

from __future__ import annotations

from dataclasses import dataclass

from simxr_policy.core import observations as obs_lib
from simxr_policy.core.networks import mlp, RunningNorm
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.rotations import axis_angle_to_mat_torch, mat_to_axis_angle
import torch
from torch import nn

NB, ND = smpl.NUM_BODIES, smpl.NUM_DOF
#: inputs: proprioception, hinge angles and velocities, PD target offsets
INPUT_SIZE = obs_lib.PROPRIO_SIZE + 3 * ND
#: outputs: velocity changes (body linear, angular; hinge) and travel (body displacement,
#: turn; hinge), in that order
OUTPUT_SIZE = 2 * (6 * NB + ND)


@dataclass(frozen=True)
class WorldModelConfig:
    """
    The world model's network, training window and loss weights.

    Fields:
        hidden: hidden layer widths of the MLP.
        lr: Adam learning rate.
        window_ticks: ticks the training loss unrolls the model over (SuperTrack: 8).
        batch_windows: windows per gradient step.
        w_pos: weight of the body position error (per m).
        w_rot: weight of the body rotation error (6-D columns, unitless).
        w_vel: weight of the body linear velocity error (per m/s).
        w_ang_vel: weight of the body angular velocity error (per rad/s).
        w_hinge: weight of the hinge angle error (per rad).
        w_hinge_vel: weight of the hinge velocity error (per rad/s).

    """

    hidden: tuple[int, ...] = (512, 512, 512)
    lr: float = 3e-4
    window_ticks: int = 8
    batch_windows: int = 256
    w_pos: float = 10.0
    w_rot: float = 1.0
    w_vel: float = 1.0
    w_ang_vel: float = 0.1
    w_hinge: float = 1.0
    w_hinge_vel: float = 0.1

    def __post_init__(self) -> None:
        """Check sizes and weights."""
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise PolicyConfigError(f'WorldModelConfig.hidden = {self.hidden!r} needs positive '
                                    'widths')
        if self.window_ticks < 1 or self.batch_windows < 1 or not self.lr > 0.0:
            raise PolicyConfigError('WorldModelConfig.window_ticks and batch_windows must be '
                                    '>= 1 and lr > 0')


@dataclass
class SimState:
    """
    A batch of humanoid states as torch tensors (world frame, SI units).

    Fields:
        pos: (B, 24, 3) body origins (m). rot: (B, 24, 3, 3) body-to-world rotations.
        lin_vel: (B, 24, 3) (m/s). ang_vel: (B, 24, 3) (rad/s).
        hinge: (B, 69) hinge angles (rad). hinge_vel: (B, 69) (rad/s).

    """

    pos: torch.Tensor
    rot: torch.Tensor
    lin_vel: torch.Tensor
    ang_vel: torch.Tensor
    hinge: torch.Tensor
    hinge_vel: torch.Tensor

    def bodies(self) -> obs_lib.BodyFrame:
        """Return the body kinematics, as the observation functions take them."""
        return obs_lib.BodyFrame(pos=self.pos, rot=self.rot, lin_vel=self.lin_vel,
                                 ang_vel=self.ang_vel)


def _to_heading(rot_root: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """World vectors (B, K, 3) into the heading frame of root rotations (B, 3, 3)."""
    return v @ obs_lib.heading_inverse(rot_root).transpose(-1, -2)


def _to_world(rot_root: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Heading-frame vectors (B, K, 3) back into the world frame."""
    return v @ obs_lib.heading_inverse(rot_root)


def tick_changes(state: SimState, after: SimState) -> torch.Tensor:
    """Return what the network predicts (B, 426) for a real tick (heading frame)."""
    root = state.rot[:, 0]
    turn = mat_to_axis_angle((after.rot @ state.rot.transpose(-1, -2)).double().numpy())
    parts = [_to_heading(root, after.lin_vel - state.lin_vel),
             _to_heading(root, after.ang_vel - state.ang_vel),
             after.hinge_vel - state.hinge_vel,
             _to_heading(root, after.pos - state.pos),
             _to_heading(root, torch.from_numpy(turn).to(state.rot.dtype)),
             after.hinge - state.hinge]
    return torch.cat([p.flatten(1) for p in parts], 1)


class WorldModel(nn.Module):
    """The learned tick of the humanoid's physics (see the module docstring)."""

    def __init__(self, config: WorldModelConfig, dt: float) -> None:
        """Build the MLP and the input/output statistics; ``dt`` is the control tick (s)."""
        super().__init__()
        self.config, self.dt = config, dt
        self.in_norm = RunningNorm(INPUT_SIZE)
        self.out_norm = RunningNorm(OUTPUT_SIZE)
        self.net = mlp([INPUT_SIZE, *config.hidden, OUTPUT_SIZE], out_gain=0.1)

    def inputs(self, state: SimState, targets: torch.Tensor) -> torch.Tensor:
        """Return the raw network input (B, 565) of a state and PD ``targets`` (B, 69, rad)."""
        proprio = obs_lib.proprioception(state.bodies())
        return torch.cat([proprio, state.hinge, state.hinge_vel, targets - state.hinge], 1)

    @torch.no_grad()
    def observe(self, state: SimState, targets: torch.Tensor, after: SimState) -> None:
        """Fold a batch of real transitions into the input and output statistics."""
        self.in_norm.update(self.inputs(state, targets))
        self.out_norm.update(tick_changes(state, after))

    def forward(self, state: SimState, targets: torch.Tensor) -> SimState:
        """Predict the state one tick after ``state`` under PD ``targets``."""
        y = self.net(self.in_norm(self.inputs(state, targets)))
        std = torch.sqrt(self.out_norm.var + self.out_norm.eps).to(y.dtype)
        change = y * std + self.out_norm.mean.to(y.dtype)
        root, half = state.rot[:, 0], OUTPUT_SIZE // 2

        def bodies(k: int, part: torch.Tensor) -> torch.Tensor:  # k-th (B, 24, 3) block
            return _to_world(root, part[:, 3 * NB * k:3 * NB * (k + 1)].reshape(-1, NB, 3))
        velocity, travel = change[:, :half], change[:, half:]
        return SimState(pos=state.pos + bodies(0, travel),
                        rot=axis_angle_to_mat_torch(bodies(1, travel)) @ state.rot,
                        lin_vel=state.lin_vel + bodies(0, velocity),
                        ang_vel=state.ang_vel + bodies(1, velocity),
                        hinge=state.hinge + travel[:, 6 * NB:],
                        hinge_vel=state.hinge_vel + velocity[:, 6 * NB:])


def state_error(pred: SimState, true: SimState, c: WorldModelConfig,
                hinges: bool = True) -> torch.Tensor:
    """Weighted mean absolute error (scalar) of predicted states against real ones."""
    err = (c.w_pos * (pred.pos - true.pos).abs().mean()
           + c.w_rot * (pred.rot[..., :2] - true.rot[..., :2]).abs().mean()
           + c.w_vel * (pred.lin_vel - true.lin_vel).abs().mean()
           + c.w_ang_vel * (pred.ang_vel - true.ang_vel).abs().mean())
    if hinges:
        err = err + (c.w_hinge * (pred.hinge - true.hinge).abs().mean()
                     + c.w_hinge_vel * (pred.hinge_vel - true.hinge_vel).abs().mean())
    return err


def rollout_loss(model: WorldModel, states: list[SimState], targets: torch.Tensor
                 ) -> torch.Tensor:
    """
    Return the world model's training loss on windows of real transitions.

    ``states``: W + 1 real states (each a batch of B windows); ``targets``: (W, B, 69) the PD
    targets that were applied. The model is unrolled from ``states[0]`` on its own
    predictions, so errors that compound over ticks are what it learns to avoid.
    """
    pred, loss = states[0], targets.new_zeros(())
    for k in range(len(states) - 1):
        pred = model(pred, targets[k])
        loss = loss + state_error(pred, states[k + 1], model.config)
    return loss / (len(states) - 1)


@torch.no_grad()
def open_loop_error(model: WorldModel, states: list[SimState], targets: torch.Tensor
                    ) -> torch.Tensor:
    """
    Return the mean body position error (m) of an open-loop rollout, per tick (W,).

    The model is unrolled from ``states[0]`` with the real ``targets`` (W, B, 69), as in
    ``rollout_loss``; entry k is the mean distance of the bodies from the real ones after
    k + 1 ticks: how far a policy rollout of that length can trust the model.
    """
    pred, errors = states[0], []
    for k in range(len(states) - 1):
        pred = model(pred, targets[k])
        errors.append((pred.pos - states[k + 1].pos).norm(dim=-1).mean())
    return torch.stack(errors)
