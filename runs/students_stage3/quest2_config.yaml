seed: 0
datasets:
- out/datasets/quest2_train
train_splits:
- train
val_datasets:
- out/datasets/quest2_val
max_sequences: 0
teacher: ''
init_from: quest2
network:
  name: light
  num_views: 4
  view_height: 60
  view_width: 80
  feature_per_view: 128
  hidden: []
  obs_clip: 5.0
pretrain:
  steps: 1500
  batch_size: 64
  lr: 0.001
  view_dropout: 0.1
finetune_encoder: false
num_envs: 32
num_workers: 1
rollout_steps: 32
updates_per_iteration: 8
batch_size: 256
lr: 0.0005
buffer_capacity: 200000
beta_iterations: 0
view_dropout: 0.1
max_distance_m: 0.5
random_start: false
total_iterations: 100000
max_wall_minutes: 85.0
checkpoint_every: 10
eval_every: 20
torch_threads: 1
sampler:
  enabled: true
  boost: 3.0
  eval_every: 25
