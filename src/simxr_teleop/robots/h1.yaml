# Robot description: Unitree H1 (19 DoF: legs 2x5 with a pitch-only ankle, torso yaw, arms 2x4).
#
# Kinematics, joint ranges, effort (N m) and velocity (rad/s) limits and link masses are the
# public figures of Unitree's h1.urdf / h1.xml (unitreerobotics/unitree_ros,
# robots/h1_description). Geometry is simplified; gains, sites and poses are this project's.
# Check every limit against the vendor's current URDF before commanding real hardware.
# Units: m, rad, kg, N m, rad/s; REP-103 frames, all link frames aligned at zero angles.
name: h1
source: unitreerobotics/unitree_ros robots/h1_description/urdf/h1.urdf
height: 1.80
base: pelvis
bodies:
  - {name: pelvis, parent: world, pos: [0, 0, 1.04], mass: 5.983, radius: 0.06,
     geoms: [{type: box, pos: [0, 0, -0.08], size: [0.07, 0.12, 0.07]}]}
  - {name: left_hip_yaw_link, parent: pelvis, pos: [0, 0.0875, -0.1742], mass: 2.965,
     radius: 0.05,
     joint: {name: left_hip_yaw_joint, axis: [0, 0, 1], range: [-0.43, 0.43],
             effort: 200, velocity: 23, kp: 300, kd: 6}}
  - {name: left_hip_roll_link, parent: left_hip_yaw_link, pos: [0.039468, 0, 0], mass: 2.715,
     radius: 0.05,
     joint: {name: left_hip_roll_joint, axis: [1, 0, 0], range: [-0.43, 0.43],
             effort: 200, velocity: 23, kp: 300, kd: 6}}
  - {name: left_hip_pitch_link, parent: left_hip_roll_link, pos: [0, 0.11536, 0], mass: 4.953,
     radius: 0.055,
     joint: {name: left_hip_pitch_joint, axis: [0, 1, 0], range: [-3.14, 2.53],
             effort: 200, velocity: 23, kp: 300, kd: 6}}
  - {name: left_knee_link, parent: left_hip_pitch_link, pos: [0, 0, -0.4], mass: 2.824,
     radius: 0.045,
     joint: {name: left_knee_joint, axis: [0, 1, 0], range: [-0.26, 2.05],
             effort: 300, velocity: 14, kp: 400, kd: 8}}
  - {name: left_ankle_link, parent: left_knee_link, pos: [0, 0, -0.4], mass: 0.725,
     radius: 0.03,
     joint: {name: left_ankle_joint, axis: [0, 1, 0], range: [-0.87, 0.52],
             effort: 40, velocity: 9, kp: 60, kd: 1.5},
     geoms: [{type: box, pos: [0.05, 0, -0.05], size: [0.14, 0.03, 0.012]}]}
  - {name: right_hip_yaw_link, parent: pelvis, pos: [0, -0.0875, -0.1742], mass: 2.965,
     radius: 0.05,
     joint: {name: right_hip_yaw_joint, axis: [0, 0, 1], range: [-0.43, 0.43],
             effort: 200, velocity: 23, kp: 300, kd: 6}}
  - {name: right_hip_roll_link, parent: right_hip_yaw_link, pos: [0.039468, 0, 0], mass: 2.715,
     radius: 0.05,
     joint: {name: right_hip_roll_joint, axis: [1, 0, 0], range: [-0.43, 0.43],
             effort: 200, velocity: 23, kp: 300, kd: 6}}
  - {name: right_hip_pitch_link, parent: right_hip_roll_link, pos: [0, -0.11536, 0],
     mass: 4.953, radius: 0.055,
     joint: {name: right_hip_pitch_joint, axis: [0, 1, 0], range: [-3.14, 2.53],
             effort: 200, velocity: 23, kp: 300, kd: 6}}
  - {name: right_knee_link, parent: right_hip_pitch_link, pos: [0, 0, -0.4], mass: 2.824,
     radius: 0.045,
     joint: {name: right_knee_joint, axis: [0, 1, 0], range: [-0.26, 2.05],
             effort: 300, velocity: 14, kp: 400, kd: 8}}
  - {name: right_ankle_link, parent: right_knee_link, pos: [0, 0, -0.4], mass: 0.725,
     radius: 0.03,
     joint: {name: right_ankle_joint, axis: [0, 1, 0], range: [-0.87, 0.52],
             effort: 40, velocity: 9, kp: 60, kd: 1.5},
     geoms: [{type: box, pos: [0.05, 0, -0.05], size: [0.14, 0.03, 0.012]}]}
  - {name: torso_link, parent: pelvis, pos: [0, 0, 0], mass: 17.789, radius: 0.05,
     joint: {name: torso_joint, axis: [0, 0, 1], range: [-2.35, 2.35],
             effort: 200, velocity: 23, kp: 300, kd: 6},
     geoms: [{type: box, pos: [0, 0, 0.25], size: [0.08, 0.13, 0.16]},
             {type: sphere, pos: [0.0, 0, 0.60], size: [0.09]}]}
  - {name: left_shoulder_pitch_link, parent: torso_link, pos: [0.0055, 0.15535, 0.42999],
     rpy: [0.43633, 0, 0], mass: 1.142, radius: 0.04,
     joint: {name: left_shoulder_pitch_joint, axis: [0, 1, 0], range: [-2.87, 2.87],
             effort: 40, velocity: 9, kp: 100, kd: 2.5}}
  - {name: left_shoulder_roll_link, parent: left_shoulder_pitch_link,
     pos: [-0.0055, 0.0565, -0.0165], rpy: [-0.43633, 0, 0], mass: 0.852, radius: 0.04,
     joint: {name: left_shoulder_roll_joint, axis: [1, 0, 0], range: [-0.34, 3.11],
             effort: 40, velocity: 9, kp: 100, kd: 2.5}}
  - {name: left_shoulder_yaw_link, parent: left_shoulder_roll_link, pos: [0, 0, -0.1343],
     mass: 0.862, radius: 0.035,
     joint: {name: left_shoulder_yaw_joint, axis: [0, 0, 1], range: [-1.3, 4.45],
             effort: 18, velocity: 20, kp: 60, kd: 1.5}}
  - {name: left_elbow_link, parent: left_shoulder_yaw_link, pos: [0.0185, 0, -0.198],
     mass: 0.745, radius: 0.03,
     joint: {name: left_elbow_joint, axis: [0, 1, 0], range: [-1.25, 2.61],
             effort: 18, velocity: 20, kp: 60, kd: 1.5},
     geoms: [{type: capsule, fromto: [0, 0, 0, 0.28, 0, -0.015], size: [0.03]}]}
  - {name: right_shoulder_pitch_link, parent: torso_link, pos: [0.0055, -0.15535, 0.42999],
     rpy: [-0.43633, 0, 0], mass: 1.142, radius: 0.04,
     joint: {name: right_shoulder_pitch_joint, axis: [0, 1, 0], range: [-2.87, 2.87],
             effort: 40, velocity: 9, kp: 100, kd: 2.5}}
  - {name: right_shoulder_roll_link, parent: right_shoulder_pitch_link,
     pos: [-0.0055, -0.0565, -0.0165], rpy: [0.43633, 0, 0], mass: 0.852, radius: 0.04,
     joint: {name: right_shoulder_roll_joint, axis: [1, 0, 0], range: [-3.11, 0.34],
             effort: 40, velocity: 9, kp: 100, kd: 2.5}}
  - {name: right_shoulder_yaw_link, parent: right_shoulder_roll_link, pos: [0, 0, -0.1343],
     mass: 0.862, radius: 0.035,
     joint: {name: right_shoulder_yaw_joint, axis: [0, 0, 1], range: [-4.45, 1.3],
             effort: 18, velocity: 20, kp: 60, kd: 1.5}}
  - {name: right_elbow_link, parent: right_shoulder_yaw_link, pos: [0.0185, 0, -0.198],
     mass: 0.745, radius: 0.03,
     joint: {name: right_elbow_joint, axis: [0, 1, 0], range: [-1.25, 2.61],
             effort: 18, velocity: 20, kp: 60, kd: 1.5},
     geoms: [{type: capsule, fromto: [0, 0, 0, 0.28, 0, -0.015], size: [0.03]}]}
sites:
  - {name: pelvis, body: pelvis, pos: [0, 0, 0]}
  - {name: head, body: torso_link, pos: [0.0, 0, 0.60]}
  - {name: left_hip, body: left_hip_pitch_link, pos: [0, 0, 0]}
  - {name: right_hip, body: right_hip_pitch_link, pos: [0, 0, 0]}
  - {name: left_foot, body: left_ankle_link, pos: [0, 0, 0]}
  - {name: right_foot, body: right_ankle_link, pos: [0, 0, 0]}
  - {name: left_shoulder, body: left_shoulder_roll_link, pos: [0, 0, 0]}
  - {name: right_shoulder, body: right_shoulder_roll_link, pos: [0, 0, 0]}
  - {name: left_hand, body: left_elbow_link, pos: [0.26, 0, -0.015]}
  - {name: right_hand, body: right_elbow_link, pos: [0.26, 0, -0.015]}
key_points:
  - {name: pelvis, site: pelvis, body: Pelvis, position_weight: 1.0, orientation_weight: 1.0,
     scale_from: [left_hip, left_foot, L_Hip, L_Ankle]}
  - {name: left_foot, site: left_foot, body: L_Ankle, anchor: [left_hip, L_Hip],
     position_weight: 1.0, orientation_weight: 0.3}
  - {name: right_foot, site: right_foot, body: R_Ankle, anchor: [right_hip, R_Hip],
     position_weight: 1.0, orientation_weight: 0.3}
  - {name: left_hand, site: left_hand, body: L_Hand, anchor: [left_shoulder, L_Shoulder],
     position_weight: 1.0}
  - {name: right_hand, site: right_hand, body: R_Hand, anchor: [right_shoulder, R_Shoulder],
     position_weight: 1.0}
  - {name: head, site: head, body: Head, anchor: [pelvis, Pelvis], position_weight: 0.3}
mappings:
  - {joint: torso_joint, kind: twist, bodies: [Pelvis, Chest], axis: [0, 0, 1]}
  - {joint: left_elbow_joint, kind: bend, bodies: [L_Shoulder, L_Elbow, L_Wrist],
     sign: -1.0, offset: 1.5708}
  - {joint: right_elbow_joint, kind: bend, bodies: [R_Shoulder, R_Elbow, R_Wrist],
     sign: -1.0, offset: 1.5708}
  - {joint: left_knee_joint, kind: bend, bodies: [L_Hip, L_Knee, L_Ankle]}
  - {joint: right_knee_joint, kind: bend, bodies: [R_Hip, R_Knee, R_Ankle]}
straight_pose: {left_elbow_joint: 1.5708, right_elbow_joint: 1.5708}
nominal_pose: {left_hip_pitch_joint: -0.4, left_knee_joint: 0.8, left_ankle_joint: -0.4,
               right_hip_pitch_joint: -0.4, right_knee_joint: 0.8, right_ankle_joint: -0.4,
               left_elbow_joint: 1.2, right_elbow_joint: 1.2}
safe_pose: {left_hip_pitch_joint: -0.4, left_knee_joint: 0.8, left_ankle_joint: -0.4,
            right_hip_pitch_joint: -0.4, right_knee_joint: 0.8, right_ankle_joint: -0.4,
            left_elbow_joint: 1.2, right_elbow_joint: 1.2}
driven_joints: []
