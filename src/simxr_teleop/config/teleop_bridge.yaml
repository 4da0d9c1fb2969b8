# Example parameters of simxr_teleop's teleop_bridge (a lifecycle node):
#   teleop_bridge --ros-args --params-file teleop_bridge.yaml
# Units: m, s, Hz, rad, rad/s, rad/s^2. Every parameter and its default is declared in
# simxr_teleop/nodes/teleop_bridge.py and the dataclasses it fills (BridgeConfig,
# RetargetConfig, SafetyConfig).
teleop_bridge:
  ros__parameters:
    robot: g1_23dof          # robots/<name>.yaml shipped with simxr_teleop, or a .yaml path
    rate_hz: 50.0            # command rate
    lookahead: 0.0           # s added to each trajectory point beyond 1/rate_hz
    require_headset: false   # the deadman also watches headset_observation
    autostart: true          # configure and activate at start (once robot joint states arrive)
    frame_id: world
    diagnostics_period: 1.0
    retarget:
      iterations: 8
      first_frame_iterations: 60
      damping: 0.0001
      posture_weight: 0.002
      mapping_weight: 0.02
      smoothness_weight: 0.002
      output_filter: 0.0
    safety:
      position_limits: true
      position_margin: 0.02
      velocity_limits: true
      velocity_scale: 0.5    # of each joint's rated velocity
      max_velocity: 6.0
      acceleration_limits: true
      max_acceleration: 60.0
      deadman: true
      deadman_timeout: 0.25
      safe_pose_after: 2.0
      estop: true
      fall_detection: true
      min_head_height: 0.8
      fall_recovery: 1.0
      ramp_in: true
      ramp_duration: 2.0
      ramp_velocity_scale: 0.3
      dry_run: false         # true: compute and log, send nothing
