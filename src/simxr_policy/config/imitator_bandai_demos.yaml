# Stage 3 of the imitator: PPO with the sampling-based tracker's demonstrations (DAPG: fit the
# actor to them first, then a cloning term beside PPO's loss), on the stance-grounded import.
#   simxr motion import ../shared/motions/bandai -o out/motions/bandai_stance   # stance grounding
#   simxr train track --motions @out/motions/bandai_stance/train.txt --out out/demos/train \
#       --set num_samples=32 --set max_ticks=120 --shard 0/2     # and 1/2 beside it
#   simxr train imitator --config src/simxr_policy/config/imitator_bandai_demos.yaml \
#       --out out/train/imitator_bandai_demos                    # Ctrl-C / SIGTERM, then --resume
# Fields of simxr_policy.core.train_config.TrainConfig; omitted ones keep their documented defaults.
seed: 2
motions: ['@out/motions/bandai_stance/train.txt']
val_motions: ['@out/motions/bandai_stance/val.txt']
init_from: src/simxr_policy/checkpoints/imitator_bandai_stage1.safetensors
demos: ['out/demos/train']
bc_pretrain_steps: 2000
max_distance_start: 0.5     # termination curriculum: 0.5 m annealed to env.max_distance
curriculum_iterations: 1500
critic_warmup_iterations: 20
total_iterations: 20000
max_wall_minutes: 900
checkpoint_every: 20
torch_threads: 1
env:
  num_envs: 128
  max_distance: 0.25
  reward:
    w_power: 0.0001
ppo:
  lr_schedule: adaptive
  lr: 1.0e-5
  target_kl: 0.01
  bc_coef: 1.0
network:
  actor_hidden: [512, 256]
  critic_hidden: [512, 256]
  init_log_std: -2.3
sampler:
  eval_every: 40
