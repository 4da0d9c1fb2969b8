# Ground-truth (reference) pose of the body at one motion frame: what the wearer really did.

# stamp: the time of the motion frame (s). frame_id: the world frame (REP-103, floor z = 0).
std_msgs/Header header

# Source motion name and frame index in it (at the motion's own frame rate).
string motion_name
uint32 frame

# Body names in SMPL order; the arrays below are parallel to it.
string[] body_names

# World pose of each body (m; unit quaternion x y z w).
geometry_msgs/Pose[] body_poses

# World velocity of each body (m/s, rad/s), by finite differences of the motion.
geometry_msgs/Twist[] body_velocities
