# Quest 2-class VR headset: four monochrome fisheye SLAM / hand-tracking cameras on the corners
# of the front plate, two looking down-forward and two looking up-sideways.
#
# Figures (see shared notes "humanoid-rigs-metrics"): 640x480 mono (UmeTrack's captures list
# 636x480; 640 keeps the training size an exact quarter), fx about 237-239 px, centre about
# (317, 240), fisheye; the lower pair 9.6 cm apart with 20 deg between axes, each 7.3 cm from
# the upper camera of its side at about 84 deg to it; the upper pair 14.6 cm apart with
# 100 deg between axes; sensors rotated in-image by 0/90/90/180 deg. The split of those angles
# into yaw and pitch is our fit, not a published calibration: the lower pair pitched 45 deg
# down (then yaw +-14.2 gives the 20 deg), the upper pair 27.9 deg up and yawed +-60.1 deg
# (100 deg apart, 84.6 deg to the lower camera of their side); of the pitches tried
# (35-65 deg) 45 comes closest to the paper's in-frame rates (wrists 92-97 %, elbows
# 61-76 %) on procedural motions. The distortion coefficients are zero (ideal equidistant
# lens) for the same reason. Replace both with a device calibration.
#
# Frames: REP-103. The headset frame sits between the eyes, x out of the face, y to the
# wearer's left, z up. A camera's extrinsic is the pose of its body frame (x along the optical
# axis, y left, z up) in the headset frame; rpy_deg = roll, pitch, yaw (fixed axes x, y, z;
# positive pitch looks down, positive yaw looks left). The optical frame (z forward, x right,
# y down) follows from it; image_rotation_deg says how the sensor is rolled: the raw image
# shows the scene rotated clockwise by that angle (rotate it counter-clockwise to see it
# upright).
name: quest2
description: Quest 2-class VR headset, four fisheye tracking cameras (side and up/down).
headset_frame_id: headset
head_body: Head
# Pose of the headset frame in the head body's frame (rest pose: x forward, z up).
head_offset:
  xyz: [0.085, 0.0, 0.01]
  rpy_deg: [0.0, 0.0, 0.0]
# Size of the images the policy sees; upright: rotate raw images upright first.
training:
  width: 160
  height: 120
  upright: false
cameras:
  - name: cam_left_down
    frame_id: headset_cam_left_down
    extrinsic:
      xyz: [0.075, 0.048, -0.03]
      rpy_deg: [0.0, 45.0, 14.2]
    resolution: [640, 480]
    intrinsics: {fx: 238.0, fy: 238.0, cx: 317.0, cy: 240.0}
    distortion: [0.0, 0.0, 0.0, 0.0]
    valid_radius_px: 330.0
    fps: 30.0
    image_rotation_deg: 0
  - name: cam_right_down
    frame_id: headset_cam_right_down
    extrinsic:
      xyz: [0.075, -0.048, -0.03]
      rpy_deg: [0.0, 45.0, -14.2]
    resolution: [640, 480]
    intrinsics: {fx: 238.0, fy: 238.0, cx: 317.0, cy: 240.0}
    distortion: [0.0, 0.0, 0.0, 0.0]
    valid_radius_px: 330.0
    fps: 30.0
    image_rotation_deg: 180
  - name: cam_left_up
    frame_id: headset_cam_left_up
    extrinsic:
      xyz: [0.045, 0.073, 0.03]
      rpy_deg: [0.0, -27.9, 60.1]
    resolution: [640, 480]
    intrinsics: {fx: 238.0, fy: 238.0, cx: 317.0, cy: 240.0}
    distortion: [0.0, 0.0, 0.0, 0.0]
    valid_radius_px: 330.0
    fps: 30.0
    image_rotation_deg: 90
  - name: cam_right_up
    frame_id: headset_cam_right_up
    extrinsic:
      xyz: [0.045, -0.073, 0.03]
      rpy_deg: [0.0, -27.9, -60.1]
    resolution: [640, 480]
    intrinsics: {fx: 238.0, fy: 238.0, cx: 317.0, cy: 240.0}
    distortion: [0.0, 0.0, 0.0, 0.0]
    valid_radius_px: 330.0
    fps: 30.0
    image_rotation_deg: 90
