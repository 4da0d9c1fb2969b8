# The Aria glasses: a headset bag scored through ROS, in lockstep: bag player -> headset
# ingestion -> student <-> sim -> evaluation. Every camera frame is used once, in order; nothing is dropped.
#   simxr launch aria_eval bag:=out/demo/cache/aria/bags/CLIP motion:=CLIP.npz \
#       frames:=163 report_dir:=out/eval/graph
# The sim starts on the motion's first frame (the bag's source motion); the graph ends when
# the avatar has played ``frames`` frames (0: on Ctrl-C), and the evaluation node writes
# report_dir/results.json (the format of ``simxr eval bags``).
arguments:
  bag: {description: 'a headset bag of the rig (simxr dataset generate)'}
  motion: {description: "the bag's source motion (.npz): the sim starts on its first frame"}
  policy: {default: aria, description: 'a shipped student (quest2, aria, headset_only) or a checkpoint'}
  rig: {default: aria, choices: [quest2, aria], description: the headset rig}
  frames: {default: 0, type: int, description: "frames to play (the bag's); 0: until Ctrl-C"}
  report_dir: {default: '', description: 'where results.json is written at the end'}
  window: {default: 4, type: int, description: 'frames the player sends ahead of the sim (1-6; the figures do not change)'}
  visuals: {default: false, type: bool, description: 'also publish the avatar on /tf, /joint_states and avatar_markers (RViz); simxr viz needs none of them'}
# Every absolute name the nodes and the bag use, made relative: the same at /, and private to
# the graph's namespace when it has one (simxr eval bags --graph runs each bag in its own).
remappings: {/tf: tf, /tf_static: tf_static, /clock: clock, /joint_states: joint_states,
             /diagnostics: diagnostics, /reference_pose: reference_pose,
             /bag_player/ack: bag_player/ack, /bag_player/loop: bag_player/loop,
             /headset/pose: headset/pose,
             /headset/cam_left_down/image_raw: headset/cam_left_down/image_raw,
             /headset/cam_left_down/camera_info: headset/cam_left_down/camera_info,
             /headset/cam_right_down/image_raw: headset/cam_right_down/image_raw,
             /headset/cam_right_down/camera_info: headset/cam_right_down/camera_info,
             /headset/cam_left_up/image_raw: headset/cam_left_up/image_raw,
             /headset/cam_left_up/camera_info: headset/cam_left_up/camera_info,
             /headset/cam_right_up/image_raw: headset/cam_right_up/image_raw,
             /headset/cam_right_up/camera_info: headset/cam_right_up/camera_info,
             /headset/slam_left/image_raw: headset/slam_left/image_raw,
             /headset/slam_left/camera_info: headset/slam_left/camera_info,
             /headset/slam_right/image_raw: headset/slam_right/image_raw,
             /headset/slam_right/camera_info: headset/slam_right/camera_info}
nodes:
  - name: bag_player
    package: simxr_sensors
    executable: bag_player
    parameters:
      - {uri: $(arg bag), lockstep: true, lockstep_ack_topic: /bag_player/ack,
         lockstep_ack_type: std_msgs/msg/UInt64,
         lockstep_wait_regex: '^/headset/.*image_raw$',
         lockstep_wait_subscribers: ['/headset/pose=2', '/reference_pose=1'],
         lockstep_pace_topic: /reference_pose}
    required: false
    # The ingestion and the evaluation listen before the first frame goes, and the frames
    # wait until their readers matched: the headset pose has two (ingestion, evaluation).
    wait_for: [headset_observation, episode_result]
  - name: headset_ingest
    package: simxr_sensors
    executable: headset_ingest
    parameters:
      - {rig: $(arg rig), reliable: true, sync: {deadline_s: 0.0},
         validate: {require_native_size: false}}
  - name: sim_node
    package: simxr_sim
    executable: sim_node
    parameters:
      - sim.yaml
      - {motions: ['$(arg motion)'], mode: lockstep, loop_reference: false,
         publish_tf: $(arg visuals), publish_markers: $(arg visuals)}
    # Tick 0 waits for the student (its acks: loaded) and the evaluation (its results), so
    # that a slow start neither trips the evaluation's idle stop nor loses a state.
    wait_for: [bag_player/ack, episode_result]
  - name: student
    package: simxr_policy
    executable: student_node
    parameters:
      - {policy: $(arg policy), mode: lockstep, ack_topic: /bag_player/ack,
         lockstep_window: $(arg window)}
  - name: eval
    package: simxr_eval
    executable: eval_node
    parameters:
      - {policy: $(arg policy), rig: $(arg rig), report_dir: $(arg report_dir),
         expected_frames: $(arg frames), idle_stop_s: 20.0}
