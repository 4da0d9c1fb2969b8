# Example parameters of the PD-only baseline policy node (simxr_policy/pd_baseline_node).
# motions must list the same motions as the sim node (it looks frames up by motion name).
pd_baseline:
  ros__parameters:
    motions: ["procedural:walk"]
    control_rate_hz: 30.0
    height_scale: 1.0
    lookahead_frames: 1
