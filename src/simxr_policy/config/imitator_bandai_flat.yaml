# Stage 2 of the shipped imitator, on references that can stand: the Bandai clips imported
# with flat feet (RetargetConfig.foot_rest='flat', the default since the tiptoe finding), a
# warm start from the stage-1 checkpoint (trained on the tiptoe import), with the leads of
# issue 10 (longer training episodes, a lighter power penalty, bigger batches).
#   simxr motion import ../shared/motions/bandai -o out/motions/bandai_flat   # flat feet (foot_rest)
#   simxr train imitator --config src/simxr_policy/config/imitator_bandai_flat.yaml \
#       --out out/train/imitator_bandai_flat            # Ctrl-C / SIGTERM, then --resume
# Fields of simxr_policy.core.train_config.TrainConfig; omitted ones keep their documented defaults.
seed: 1
motions: ['@out/motions/bandai_flat/train.txt']
val_motions: ['@out/motions/bandai_flat/val.txt']
init_from: src/simxr_policy/checkpoints/imitator_bandai_stage1.safetensors
max_distance_start: 0.5     # termination curriculum: 0.5 m annealed to env.max_distance
curriculum_iterations: 1500
critic_warmup_iterations: 20   # fit the fresh critic before the actor moves
total_iterations: 20000
max_wall_minutes: 900       # several sessions: resume with --resume
checkpoint_every: 20
torch_threads: 1
env:
  num_envs: 128
  max_distance: 0.25        # PHC's training termination distance (m), the curriculum's end
  reward:
    w_power: 0.0001         # stage 1's 0.0005 cost a fifth of the reward per tick
ppo:
  lr_schedule: adaptive
  lr: 1.0e-5                # stage 1 ended at 8.8e-6; 1e-4 undid the warm start
  target_kl: 0.01
network:
  actor_hidden: [512, 256]
  critic_hidden: [512, 256]
  init_log_std: -2.3
sampler:
  eval_every: 60
