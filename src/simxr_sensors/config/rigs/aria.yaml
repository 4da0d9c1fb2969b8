# Project Aria (Gen 1) AR glasses: the two global-shutter monochrome SLAM cameras.
#
# Figures (see shared notes "humanoid-rigs-metrics", from projectaria_tools sample recordings
# and the spec sheet): 640x480, 150 x 120 deg field of view, 30 fps, fisheye with f about
# 241-242 px, centre about (320, 241), valid radius 330 px (about 78 deg half-angle). In the
# central pupil frame the cameras sit 6.9 cm left/right, 0.2 cm up and 0.9 cm forward, yawed
# 37.5 deg outward and pitched 3 deg down. The sensors are mounted sideways: raw images come
# out rotated by 90 deg. Aria's own lens model (FisheyeRadTanThinPrism) is approximated here
# by an ideal equidistant lens (zero coefficients); replace with a device calibration.
#
# Frames and angle conventions: see quest2.yaml. The headset frame is Aria's central pupil
# frame re-expressed in REP-103 (x forward, y left, z up).
name: aria
description: Project Aria glasses, two forward-outward fisheye SLAM cameras.
headset_frame_id: headset
head_body: Head
head_offset:
  xyz: [0.085, 0.0, 0.01]
  rpy_deg: [0.0, 0.0, 0.0]
# The paper feeds Aria views upright: 2 x 160 (high) x 120 (wide).
training:
  width: 120
  height: 160
  upright: true
cameras:
  - name: slam_left
    frame_id: headset_slam_left
    extrinsic:
      xyz: [0.009, 0.069, 0.002]
      rpy_deg: [0.0, 3.0, 37.5]
    resolution: [640, 480]
    intrinsics: {fx: 241.5, fy: 241.5, cx: 320.0, cy: 241.0}
    distortion: [0.0, 0.0, 0.0, 0.0]
    valid_radius_px: 330.0
    fps: 30.0
    image_rotation_deg: 90
  - name: slam_right
    frame_id: headset_slam_right
    extrinsic:
      xyz: [0.009, -0.069, 0.002]
      rpy_deg: [0.0, 3.0, -37.5]
    resolution: [640, 480]
    intrinsics: {fx: 241.5, fy: 241.5, cx: 320.0, cy: 241.0}
    distortion: [0.0, 0.0, 0.0, 0.0]
    valid_radius_px: 330.0
    fps: 30.0
    image_rotation_deg: 90
