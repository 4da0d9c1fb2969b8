# One synchronized, validated observation of an XR headset: its pose and its tracking-camera
# views, preprocessed for the policy. Published by the headset ingestion node at camera rate.

# stamp: the time of the camera exposure the views were synchronized to (s, ROS time).
# frame_id: the world frame the headset pose is expressed in (REP-103: x forward, y left,
# z up; usually "world").
std_msgs/Header header

# Name of the rig description the views come from, e.g. "quest2" or "aria".
string rig

# Pose of the headset frame in header.frame_id (m; unit quaternion, x y z w). The headset
# frame is REP-103 too: x out of the wearer's face, y to the wearer's left, z up.
geometry_msgs/Pose headset_pose

# Velocity of the headset frame in header.frame_id (m/s, rad/s), from finite differences of
# successive poses; zero on the first observation after a reset.
geometry_msgs/Twist headset_twist

# Camera names, in rig order; views and view_valid are parallel to it.
string[] camera_names

# Preprocessed views: mono8, resized/cropped to the policy's input and rotated upright.
# An invalid view is still present, zero-filled, with the policy's size.
sensor_msgs/Image[] views

# True where the view holds a real image of this instant; false where the camera was
# missing, late or rejected (the policy must ignore that view).
bool[] view_valid

# Counter of observations since the ingestion node started or was reset.
uint64 sequence
