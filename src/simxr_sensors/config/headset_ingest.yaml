# Example parameters of the headset_ingest node (the values are the defaults).
# Run: ros_ws/install/simxr_sensors/lib/simxr_sensors/headset_ingest \
#        --ros-args --params-file src/simxr_sensors/config/headset_ingest.yaml
# Topics can also be remapped: -r /headset/cam_left_down/image_raw:=/my/left/image
headset_ingest:
  ros__parameters:
    rig: quest2                                 # config/rigs/<name>.yaml, or a .yaml path
    image_topic: /headset/{camera}/image_raw    # {rig}, {camera}: the rig's names; the
    camera_info_topic: /headset/{camera}/camera_info  # topics of simxr_data's bags
    pose_topic: /headset/pose                   # geometry_msgs/PoseStamped
    reset_topic: /bag_player/loop               # replay time jumps ('' : none)
    output_topic: headset_observation           # simxr_msgs/HeadsetObservation
    pose_convention: rep103                     # rep103 simxr openxr unity smpl_yup aria, or
                                                # 'world=-z,-x,+y;headset=-z,-x,+y'
    world_frame_id: world
    reliable: false                  # true: reliable subscriptions (bag checks); false: best
                                     # effort, matches sensor-data publishers too
    queue_depth: 10
    poll_period_s: 0.01              # how often overdue frame sets are finalized
    diagnostics_period_s: 1.0
    latency_window: 600              # samples per latency stage (p50/p99 on /diagnostics)
    calibrate_on_start: false        # run the standing calibration once at start
    sync:
      slop_s: 0.005                  # largest spread of camera stamps in one frame set
      queue_size: 8                  # open frame sets at most
      deadline_s: 0.1                # wall s a set waits for a late camera / its pose; 0: off
                                     # (use 0 with the bag player's lockstep mode)
      pose_wait_s: 0.1               # more wall s when only the set's pose is missing
      stamp_horizon_s: 0.1           # give up on a camera once others are this far ahead
      pose_interpolate: true         # interpolate the pose at the camera stamp
      pose_max_gap_s: 0.1            # ... between poses at most this far apart
      pose_slop_s: 0.02              # else the nearest pose within this; else stale: none
      pose_buffer_s: 2.0
      min_valid_views: 1             # fewer valid views: no observation
    validate:
      require_native_size: true      # reject images not of the rig's resolution
      quat_norm_tolerance: 0.05      # |norm - 1| above: rejected; below: renormalized
      max_speed_mps: 10.0            # pose jump: faster than this ...
      max_angular_speed_rps: 30.0    # ... or turning faster than this
      jump_tolerance_m: 0.05
      jump_tolerance_rad: 0.2
      jump_reset_count: 3            # this many consistent jumped poses: a recentre, accepted
      time_jump_s: 1.0               # stamps back by more: a time jump, everything resets
    preprocess:
      width: 0                       # 0: the rig's training size
      height: 0
      upright: rig                   # rig (training.upright), on, off
      fisheye_mask: true             # zero the pixels outside the lens' image circle
      interpolation: area            # area, linear, nearest
    calibration:
      still_window_s: 1.0            # stand still this long ...
      still_max_position_m: 0.015    # ... within this of the mean position ...
      still_max_rotation_deg: 3.0    # ... and this of the mean orientation ...
      max_tilt_deg: 25.0             # ... looking ahead (pitch and roll below this)
      min_samples: 10
      timeout_s: 10.0                # ~/calibrate gives up after this
      floor: avatar                  # avatar: shift the headset onto the avatar's standing
                                     # height (the paper); tracked: the floor is z = floor_z_m
      floor_z_m: 0.0
      estimate_height_scale: true    # tracked: derive the humanoid's height scale
      height_scale: 1.0              # the humanoid's scale otherwise
      min_height_scale: 0.5
      max_height_scale: 1.5
      headset_above_head_m: -1.0     # < 0: from the rig's head_offset
      directory: ''                  # save results as <directory>/<user>/<session>.yaml
      user: default
      session: ''                    # '' : the UTC time of the calibration
      load_on_start: false           # apply the newest saved calibration of the user
