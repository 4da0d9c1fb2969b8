# Stage 3 of the imitator: the critic at its own learning rate (PPOConfig.critic_lr) and the
# broad pelvis term (RewardConfig.w_root), the two levers of runs/ppo_critic/ (13% fewer falls,
# val time up rising through the run), on every train clip of the stance-grounded import,
# warm start from the flat-foot stage 2 (runs/imitator_bandai_flat/, 47.9% on flat val).
#   simxr motion import ../shared/motions/bandai -o out/motions/bandai_stance
#   simxr train imitator --config src/simxr_policy/config/imitator_bandai_critic.yaml \
#       --out out/train/imitator_bandai_critic          # Ctrl-C / SIGTERM, then --resume
# Fields of simxr_policy.core.train_config.TrainConfig; omitted ones keep their documented defaults.
seed: 1
motions: ['@out/motions/bandai_stance/train.txt']
val_motions: ['@out/motions/bandai_stance/val.txt']
init_from: runs/imitator_bandai_flat/actor.safetensors
max_distance_start: 0.5     # no curriculum: PHC's evaluation distance throughout (episodes
critic_warmup_iterations: 20  # ~3x longer than at 0.25 m, so the policy learns from falls)
total_iterations: 20000
max_wall_minutes: 900       # several sessions: resume with --resume
checkpoint_every: 20
torch_threads: 2
env:
  num_envs: 128
  num_workers: 2
  max_distance: 0.5
  reward:
    w_power: 0.0001
    w_root: 0.2             # DeepMimic's broad pelvis kernel: says which way is back
ppo:
  lr_schedule: adaptive
  lr: 1.0e-5
  critic_lr: 3.0e-4         # the critic's own rate: the KL-adapted ~1e-5 left it unfitted
  target_kl: 0.01
network:
  actor_hidden: [512, 256]
  critic_hidden: [512, 256]
  init_log_std: -2.3
sampler:
  eval_every: 40
