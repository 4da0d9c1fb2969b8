# Full state of the simulated humanoid after one control tick. Published by the sim node.

# stamp: the simulated time of this state (s; /clock time in simulated-time mode).
# frame_id: the world frame (REP-103: x forward, y left, z up; the floor is z = 0).
std_msgs/Header header

# Control ticks since the last episode reset; the PD target that answers this state carries
# the same tick.
uint64 tick

# Simulated time since the last reset (s).
float64 sim_time

# Body names in SMPL order (24 for the SMPL humanoid); the per-body arrays are parallel.
string[] body_names

# Pose of each body frame in the world frame (m; unit quaternion x y z w).
geometry_msgs/Pose[] body_poses

# Velocity of each body frame in the world frame: linear (m/s) of the body origin, angular
# (rad/s).
geometry_msgs/Twist[] body_velocities

# True where the body touches the floor in this tick.
bool[] body_contacts

# Actuated hinge names (69 for the SMPL humanoid); positions (rad) and velocities (rad/s).
string[] joint_names
float64[] joint_positions
float64[] joint_velocities

# True once the fall detector fired in this episode (see the sim node's fall parameters).
bool fallen

# True when the physics diverged (NaN/Inf) in this tick and the episode was reset.
bool diverged

# Name of the reference motion the episode was reset to, and its current frame (empty and
# 0 when none is loaded).
string motion_name
uint32 motion_frame
