seed: 1
motions:
- '@out/motions/bandai_stance/train.txt'
val_motions:
- '@out/motions/bandai_stance/val.txt'
total_iterations: 20000
max_wall_minutes: 140.0
checkpoint_every: 20
torch_threads: 2
device: cpu
init_from: runs/imitator_bandai_flat/actor.safetensors
max_distance_start: 0.5
curriculum_iterations: 1000
critic_warmup_iterations: 20
demos: []
bc_pretrain_steps: 0
bc_pretrain_batch: 1024
bc_pretrain_lr: 0.0001
algo: ppo
env:
  num_envs: 128
  num_workers: 2
  max_distance: 0.5
  max_episode_ticks: 300
  action_mode: residual
  residual_scale: 0.5
  target_lead_s: 0.0
  tracked_bodies: []
  future_ticks: []
  random_start: true
  humanoid:
    height_scale: 1.0
    physics_dt: 0.004166666666666667
    control_rate_hz: 30.0
    kp_scale: 1.0
    kd_scale: 1.0
    torque_scale: 1.0
    armature: 0.01
    self_collision: true
    friction: 1.0
    solver_iterations: 50
    divergence_speed_limit: 500.0
    raise_on_divergence: false
  reward:
    w_pos: 0.5
    k_pos: 100.0
    w_rot: 0.3
    k_rot: 10.0
    w_vel: 0.1
    k_vel: 0.1
    w_ang_vel: 0.1
    k_ang_vel: 0.1
    w_root: 0.2
    k_root: 10.0
    w_power: 0.0001
    power_clip: 0.5
ppo:
  rollout_steps: 32
  lr_schedule: adaptive
  target_kl: 0.01
  epochs: 4
  minibatches: 4
  lr: 1.0e-05
  lr_final: 1.0e-06
  critic_lr: 0.0003
  gamma: 0.97
  gae_lambda: 0.95
  clip: 0.2
  value_clip: null
  vf_coef: 0.5
  ent_coef: 0.0
  max_grad_norm: 1.0
  min_log_std: -3.0
  smooth_coef: 0.0
  bc_coef: 0.0
network:
  actor_hidden:
  - 512
  - 256
  critic_hidden:
  - 512
  - 256
  init_log_std: -2.3
  obs_clip: 5.0
sampler:
  enabled: true
  boost: 3.0
  eval_every: 80
supertrack:
  world_model:
    hidden:
    - 512
    - 512
    - 512
    lr: 0.0003
    window_ticks: 8
    batch_windows: 256
    w_pos: 10.0
    w_rot: 1.0
    w_vel: 1.0
    w_ang_vel: 0.1
    w_hinge: 1.0
    w_hinge_vel: 0.1
  replay_ticks: 1024
  collect_ticks: 32
  warmup_iterations: 20
  world_model_updates: 8
  policy_updates: 4
  policy_window_ticks: 32
  policy_batch_windows: 64
  policy_lr: 3.0e-05
  w_pos: 10.0
  w_rot: 1.0
  w_vel: 0.5
  w_ang_vel: 0.05
  w_action: 0.01
  rollout_noise: true
