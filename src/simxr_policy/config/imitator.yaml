# simxr train imitator --config src/simxr_policy/config/imitator.yaml --out out/train/imitator
# Fields of simxr_policy.core.train_config.TrainConfig; omitted ones keep their documented defaults.
# A run on the built-in procedural motions only: it needs no external data. The shipped
# imitator is trained with imitator_bandai.yaml on real motion capture.
seed: 0
motions:
  - procedural:stand:10:0
  - procedural:stand:10:1
  - procedural:walk:10:0
  - procedural:walk:10:1
  - procedural:turn:10:0
  - procedural:turn:10:1
  - procedural:wave:10:0
  - procedural:wave:10:1
  - procedural:squat:10:0
  - procedural:squat:10:1
  - procedural:step:10:0
  - procedural:step:10:1
total_iterations: 1400
max_wall_minutes: 40
checkpoint_every: 25
torch_threads: 1            # 2 threads: 1.0 -> 5-11 s per update when the cores are shared
env:
  num_envs: 64
  num_workers: 0            # 0: one physics process per CPU core
  max_distance: 0.25        # PHC's training termination distance (m)
  max_episode_ticks: 300
  action_mode: residual     # PD target = reference hinge angles + residual_scale * action
  residual_scale: 0.5
  random_start: true
  reward:                   # PHC's terms and weights
    w_pos: 0.5
    k_pos: 100.0
    w_rot: 0.3
    k_rot: 10.0
    w_vel: 0.1
    k_vel: 0.1
    w_ang_vel: 0.1
    k_ang_vel: 0.1
    w_power: 0.0005
    power_clip: 0.5
ppo:
  rollout_steps: 32
  epochs: 4
  minibatches: 4
  lr_schedule: adaptive     # rl_games / PHC: keep the update's KL near target_kl
  target_kl: 0.01
  lr: 1.0e-4
  lr_final: 1.0e-6
  gamma: 0.97
  gae_lambda: 0.95
  clip: 0.2
  vf_coef: 0.5
  ent_coef: 0.0
  max_grad_norm: 1.0
network:
  actor_hidden: [512, 256]
  critic_hidden: [512, 256]
  init_log_std: -2.3        # std 0.1 x residual_scale 0.5 = 0.05 rad of exploration noise
sampler:
  enabled: true
  boost: 3.0
  eval_every: 25
