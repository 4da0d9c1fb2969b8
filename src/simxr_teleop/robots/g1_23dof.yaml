# Robot description: Unitree G1, 23-DoF variant (legs 2x6, waist yaw, arms 2x5 with wrist roll).
#
# Kinematics (joint origins, rpy, axes), joint ranges, effort (N m) and velocity (rad/s) limits
# and link masses are the public figures of Unitree's g1_23dof.urdf (unitreerobotics/unitree_ros,
# robots/g1_description). The geometry is simplified to capsules and boxes (the vendor meshes
# are not shipped); the PD gains, key-point sites and poses are this project's choices.
# Check every limit against the vendor's current URDF before commanding real hardware.
#
# Units: m, rad, kg, N m, rad/s. Frames: REP-103 (x forward, y left, z up); at zero joint
# angles every link frame is aligned with the pelvis frame (legs straight, upper arms down,
# elbows bent 90 degrees with the forearm pointing forward).
name: g1_23dof
source: unitreerobotics/unitree_ros robots/g1_description/g1_23dof.urdf
height: 1.32            # m, standing
base: pelvis
bodies:
  - {name: pelvis, parent: world, pos: [0, 0, 0.793], mass: 3.813, radius: 0.05,
     geoms: [{type: box, pos: [0, 0, -0.06], size: [0.06, 0.09, 0.05]}]}
  # Left leg
  - {name: left_hip_pitch_link, parent: pelvis, pos: [0, 0.064452, -0.1027], mass: 1.35,
     radius: 0.04,
     joint: {name: left_hip_pitch_joint, axis: [0, 1, 0], range: [-2.5307, 2.8798],
             effort: 88, velocity: 32, kp: 150, kd: 4}}
  - {name: left_hip_roll_link, parent: left_hip_pitch_link, pos: [0, 0.052, -0.030465],
     rpy: [0, -0.1749, 0], mass: 1.52, radius: 0.045,
     joint: {name: left_hip_roll_joint, axis: [1, 0, 0], range: [-0.5236, 2.9671],
             effort: 88, velocity: 32, kp: 150, kd: 4}}
  - {name: left_hip_yaw_link, parent: left_hip_roll_link, pos: [0.025001, 0, -0.12412],
     mass: 1.702, radius: 0.045,
     joint: {name: left_hip_yaw_joint, axis: [0, 0, 1], range: [-2.7576, 2.7576],
             effort: 88, velocity: 32, kp: 150, kd: 4}}
  - {name: left_knee_link, parent: left_hip_yaw_link, pos: [-0.078273, 0.0021489, -0.17734],
     rpy: [0, 0.1749, 0], mass: 1.932, radius: 0.04,
     joint: {name: left_knee_joint, axis: [0, 1, 0], range: [-0.087267, 2.8798],
             effort: 139, velocity: 20, kp: 200, kd: 5}}
  - {name: left_ankle_pitch_link, parent: left_knee_link, pos: [0, -9.4445e-05, -0.30001],
     mass: 0.074, radius: 0.025,
     joint: {name: left_ankle_pitch_joint, axis: [0, 1, 0], range: [-0.87267, 0.5236],
             effort: 35, velocity: 30, kp: 40, kd: 1}}
  - {name: left_ankle_roll_link, parent: left_ankle_pitch_link, pos: [0, 0, -0.017558],
     mass: 0.608, radius: 0.02,
     joint: {name: left_ankle_roll_joint, axis: [1, 0, 0], range: [-0.2618, 0.2618],
             effort: 35, velocity: 30, kp: 40, kd: 1},
     geoms: [{type: box, pos: [0.035, 0, -0.022], size: [0.09, 0.035, 0.012]}]}
  # Right leg
  - {name: right_hip_pitch_link, parent: pelvis, pos: [0, -0.064452, -0.1027], mass: 1.35,
     radius: 0.04,
     joint: {name: right_hip_pitch_joint, axis: [0, 1, 0], range: [-2.5307, 2.8798],
             effort: 88, velocity: 32, kp: 150, kd: 4}}
  - {name: right_hip_roll_link, parent: right_hip_pitch_link, pos: [0, -0.052, -0.030465],
     rpy: [0, -0.1749, 0], mass: 1.52, radius: 0.045,
     joint: {name: right_hip_roll_joint, axis: [1, 0, 0], range: [-2.9671, 0.5236],
             effort: 88, velocity: 32, kp: 150, kd: 4}}
  - {name: right_hip_yaw_link, parent: right_hip_roll_link, pos: [0.025001, 0, -0.12412],
     mass: 1.702, radius: 0.045,
     joint: {name: right_hip_yaw_joint, axis: [0, 0, 1], range: [-2.7576, 2.7576],
             effort: 88, velocity: 32, kp: 150, kd: 4}}
  - {name: right_knee_link, parent: right_hip_yaw_link,
     pos: [-0.078273, -0.0021489, -0.17734], rpy: [0, 0.1749, 0], mass: 1.932, radius: 0.04,
     joint: {name: right_knee_joint, axis: [0, 1, 0], range: [-0.087267, 2.8798],
             effort: 139, velocity: 20, kp: 200, kd: 5}}
  - {name: right_ankle_pitch_link, parent: right_knee_link, pos: [0, 9.4445e-05, -0.30001],
     mass: 0.074, radius: 0.025,
     joint: {name: right_ankle_pitch_joint, axis: [0, 1, 0], range: [-0.87267, 0.5236],
             effort: 35, velocity: 30, kp: 40, kd: 1}}
  - {name: right_ankle_roll_link, parent: right_ankle_pitch_link, pos: [0, 0, -0.017558],
     mass: 0.608, radius: 0.02,
     joint: {name: right_ankle_roll_joint, axis: [1, 0, 0], range: [-0.2618, 0.2618],
             effort: 35, velocity: 30, kp: 40, kd: 1},
     geoms: [{type: box, pos: [0.035, 0, -0.022], size: [0.09, 0.035, 0.012]}]}
  # Waist and torso (the head is a fixed part of the torso link; mass torso 8.562 + head 1.036)
  - {name: torso_link, parent: pelvis, pos: [-0.0039635, 0, 0.054], mass: 9.598, radius: 0.04,
     joint: {name: waist_yaw_joint, axis: [0, 0, 1], range: [-2.618, 2.618],
             effort: 88, velocity: 32, kp: 200, kd: 5},
     geoms: [{type: box, pos: [0.0, 0, 0.16], size: [0.06, 0.1, 0.11]},
             {type: sphere, pos: [0.005, 0, 0.40], size: [0.075]}]}
  # Left arm
  - {name: left_shoulder_pitch_link, parent: torso_link, pos: [0.0039563, 0.10022, 0.23778],
     rpy: [0.27931, 5.4949e-05, -0.00019159], mass: 0.718, radius: 0.03,
     joint: {name: left_shoulder_pitch_joint, axis: [0, 1, 0], range: [-3.0892, 2.6704],
             effort: 25, velocity: 37, kp: 80, kd: 2}}
  - {name: left_shoulder_roll_link, parent: left_shoulder_pitch_link, pos: [0, 0.038, -0.013831],
     rpy: [-0.27925, 0, 0], mass: 0.643, radius: 0.03,
     joint: {name: left_shoulder_roll_joint, axis: [1, 0, 0], range: [-1.5882, 2.2515],
             effort: 25, velocity: 37, kp: 80, kd: 2}}
  - {name: left_shoulder_yaw_link, parent: left_shoulder_roll_link, pos: [0, 0.00624, -0.1032],
     mass: 0.734, radius: 0.03,
     joint: {name: left_shoulder_yaw_joint, axis: [0, 0, 1], range: [-2.618, 2.618],
             effort: 25, velocity: 37, kp: 60, kd: 1.5}}
  - {name: left_elbow_link, parent: left_shoulder_yaw_link, pos: [0.015783, 0, -0.080518],
     mass: 0.6, radius: 0.028,
     joint: {name: left_elbow_joint, axis: [0, 1, 0], range: [-1.0472, 2.0944],
             effort: 25, velocity: 37, kp: 60, kd: 1.5}}
  - {name: left_wrist_roll_link, parent: left_elbow_link, pos: [0.1, 0.00188791, -0.01],
     mass: 0.357, radius: 0.025,
     joint: {name: left_wrist_roll_joint, axis: [1, 0, 0], range: [-1.972222054, 1.972222054],
             effort: 25, velocity: 37, kp: 20, kd: 0.5},
     geoms: [{type: capsule, fromto: [0.02, 0, 0, 0.13, 0, 0], size: [0.025]}]}
  # Right arm
  - {name: right_shoulder_pitch_link, parent: torso_link, pos: [0.0039563, -0.10021, 0.23778],
     rpy: [-0.27931, 5.4949e-05, 0.00019159], mass: 0.718, radius: 0.03,
     joint: {name: right_shoulder_pitch_joint, axis: [0, 1, 0], range: [-3.0892, 2.6704],
             effort: 25, velocity: 37, kp: 80, kd: 2}}
  - {name: right_shoulder_roll_link, parent: right_shoulder_pitch_link,
     pos: [0, -0.038, -0.013831], rpy: [0.27925, 0, 0], mass: 0.643, radius: 0.03,
     joint: {name: right_shoulder_roll_joint, axis: [1, 0, 0], range: [-2.2515, 1.5882],
             effort: 25, velocity: 37, kp: 80, kd: 2}}
  - {name: right_shoulder_yaw_link, parent: right_shoulder_roll_link,
     pos: [0, -0.00624, -0.1032], mass: 0.734, radius: 0.03,
     joint: {name: right_shoulder_yaw_joint, axis: [0, 0, 1], range: [-2.618, 2.618],
             effort: 25, velocity: 37, kp: 60, kd: 1.5}}
  - {name: right_elbow_link, parent: right_shoulder_yaw_link, pos: [0.015783, 0, -0.080518],
     mass: 0.6, radius: 0.028,
     joint: {name: right_elbow_joint, axis: [0, 1, 0], range: [-1.0472, 2.0944],
             effort: 25, velocity: 37, kp: 60, kd: 1.5}}
  - {name: right_wrist_roll_link, parent: right_elbow_link, pos: [0.1, -0.00188791, -0.01],
     mass: 0.357, radius: 0.025,
     joint: {name: right_wrist_roll_joint, axis: [1, 0, 0], range: [-1.972222054, 1.972222054],
             effort: 25, velocity: 37, kp: 20, kd: 0.5},
     geoms: [{type: capsule, fromto: [0.02, 0, 0, 0.13, 0, 0], size: [0.025]}]}

# Named points on the robot (body frame offsets, m).
sites:
  - {name: pelvis, body: pelvis, pos: [0, 0, 0]}
  - {name: head, body: torso_link, pos: [0.005, 0, 0.40]}
  - {name: left_hip, body: left_hip_pitch_link, pos: [0, 0, 0]}
  - {name: right_hip, body: right_hip_pitch_link, pos: [0, 0, 0]}
  - {name: left_foot, body: left_ankle_roll_link, pos: [0, 0, 0]}
  - {name: right_foot, body: right_ankle_roll_link, pos: [0, 0, 0]}
  - {name: left_shoulder, body: left_shoulder_roll_link, pos: [0, 0, 0]}
  - {name: right_shoulder, body: right_shoulder_roll_link, pos: [0, 0, 0]}
  - {name: left_hand, body: left_wrist_roll_link, pos: [0.08, 0, 0]}
  - {name: right_hand, body: right_wrist_roll_link, pos: [0.08, 0, 0]}

# What the retargeting matches: a robot site to an SMPL body of the avatar. A key point with
# an anchor matches the anchor-to-point vector, scaled by the ratio of the robot's and the
# avatar's anchor-to-point distances in their straight poses (or by an explicit scale); the
# pelvis matches the avatar's pelvis position scaled by the leg ratio. Orientation targets
# take the avatar body's world orientation (SMPL frames are world-aligned in the rest pose,
# as these sites are in the straight pose).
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

# Kinematic mapping: joint angles read off the avatar, used as the IK's posture reference.
# twist: rotation of child relative to parent about an axis of the parent frame;
# bend: angle between the bones (a->b) and (b->c); joint = offset + sign * angle.
mappings:
  - {joint: waist_yaw_joint, kind: twist, bodies: [Pelvis, Chest], axis: [0, 0, 1]}
  - {joint: left_elbow_joint, kind: bend, bodies: [L_Shoulder, L_Elbow, L_Wrist],
     sign: -1.0, offset: 1.5708}
  - {joint: right_elbow_joint, kind: bend, bodies: [R_Shoulder, R_Elbow, R_Wrist],
     sign: -1.0, offset: 1.5708}
  - {joint: left_knee_joint, kind: bend, bodies: [L_Hip, L_Knee, L_Ankle]}
  - {joint: right_knee_joint, kind: bend, bodies: [R_Hip, R_Knee, R_Ankle]}

# Limbs straight (the pose the key-point scales are measured in): elbows at 90 degrees of
# joint angle straighten the G1 forearm.
straight_pose: {left_elbow_joint: 1.5708, right_elbow_joint: 1.5708}
# Posture reference where no mapping applies (Unitree's default standing pose, elbows bent).
nominal_pose: {left_hip_pitch_joint: -0.1, left_knee_joint: 0.3, left_ankle_pitch_joint: -0.2,
               right_hip_pitch_joint: -0.1, right_knee_joint: 0.3, right_ankle_pitch_joint: -0.2,
               left_elbow_joint: 1.2, right_elbow_joint: 1.2,
               left_shoulder_roll_joint: 0.15, right_shoulder_roll_joint: -0.15}
# Where the bridge sends the robot when the operator's data stops for good.
safe_pose: {left_hip_pitch_joint: -0.1, left_knee_joint: 0.3, left_ankle_pitch_joint: -0.2,
            right_hip_pitch_joint: -0.1, right_knee_joint: 0.3, right_ankle_pitch_joint: -0.2,
            left_elbow_joint: 1.2, right_elbow_joint: 1.2,
            left_shoulder_roll_joint: 0.15, right_shoulder_roll_joint: -0.15}
# Joints the bridge commands (empty or absent: every joint, in body order).
driven_joints: []
