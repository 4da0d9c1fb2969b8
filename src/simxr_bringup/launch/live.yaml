# The live graph: a headset driver's topics (REP-103 images and pose, e.g. a Quest or Aria
# bridge, or `simxr bag play` at rate 1) -> headset ingestion -> student <-> sim in real
# time (30 Hz) -> evaluation (the head rule against the headset, plausibility).
#   simxr launch live rig:=quest2
# Stale inputs stop the student's commands (the sim's PD holds the last targets) until fresh
# observations come; /diagnostics says so. On the budget of 2 cores (bench/bench_live_graph.py):
# the ingestion keeps 2 frames per camera (when it falls behind it drops old frames instead
# of serving them late) and the student runs ONNX Runtime (4.2 ms of CPU a call, torch 6.1).
arguments:
  policy: {default: quest2, description: 'a shipped student (quest2, aria, headset_only) or a checkpoint'}
  rig: {default: quest2, choices: [quest2, aria], description: the headset rig}
  motion: {default: 'procedural:stand:3600', description: 'the start pose (its first frame)'}
  report_dir: {default: '', description: 'where results.json is written at Ctrl-C'}
  visuals: {default: false, type: bool, description: 'also publish the avatar on /tf, /joint_states and avatar_markers (RViz); simxr viz needs none of them'}
nodes:
  - name: headset_ingest
    package: simxr_sensors
    executable: headset_ingest
    parameters:
      - {rig: $(arg rig), queue_depth: 2, validate: {require_native_size: false}}
  - name: sim_node
    package: simxr_sim
    executable: sim_node
    parameters:
      - sim.yaml
      - {motions: ['$(arg motion)'], mode: realtime, loop_reference: false,
         publish_tf: $(arg visuals), publish_markers: $(arg visuals)}
  - name: student
    package: simxr_policy
    executable: student_node
    parameters:
      - {policy: $(arg policy), mode: realtime, ack_topic: '', backend: onnx}
  - name: eval
    package: simxr_eval
    executable: eval_node
    parameters:
      - {policy: $(arg policy), rig: $(arg rig), report_dir: $(arg report_dir),
         reliable_pose: false}   # the driver's pose is best effort
