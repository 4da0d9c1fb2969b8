# The paper's network (a siamese ResNet18 with GroupNorm per view, MLP [2048, 1536, 1024,
# 1024, 512, 512]) on the four Quest 2 views, trained as far as 2 CPU cores allow: ResNet18
# trains at a few samples/s here, so the encoder's key-point pre-training is short (200
# steps of 16 frames) and distillation runs on its cached features. The views are the light
# student's 60 x 80, so the two differ in the encoder alone.
#   simxr train student --config src/simxr_policy/config/student_quest2_resnet18.yaml \
#       --out out/train/student_quest2_resnet18
datasets: [out/datasets/quest2_train]
val_datasets: [out/datasets/quest2_val]
network:
  name: resnet18
  num_views: 4
  view_height: 60
  view_width: 80
pretrain:
  steps: 200
  batch_size: 16
total_iterations: 300
max_wall_minutes: 20
eval_every: 15
checkpoint_every: 10
