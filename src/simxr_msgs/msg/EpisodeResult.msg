# Evaluation of one episode with the paper's metrics (section 4 of the SimXR paper).

# stamp: when the episode ended (s).
std_msgs/Header header

string motion_name
string policy
uint32 frames

# Success: the head stayed within 0.5 m of the headset (reference head) at every frame.
bool success
# First frame at which the success criterion failed (frames when it never did).
uint32 failure_frame

# Mean errors over the episode's frames and the metric joints, in millimetres.
float64 g_mpjpe_mm
float64 mpjpe_mm
float64 pa_mpjpe_mm
# Errors of velocity (mm/frame) and acceleration (mm/frame^2), not divided by dt.
float64 vel_error_mm
float64 accel_error_mm

# Per-joint global position error (mm), parallel to joint_names.
string[] joint_names
float64[] per_joint_error_mm
