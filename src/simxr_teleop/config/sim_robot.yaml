# Example parameters of simxr_teleop's sim_robot (the simulated robot):
#   sim_robot --ros-args --params-file sim_robot.yaml
# Declared in simxr_teleop/nodes/sim_robot_node.py (SimRobotNodeConfig, SimRobotConfig).
sim_robot:
  ros__parameters:
    robot: g1_23dof
    rate_hz: 100.0           # joint state rate
    base_mode: follow        # fixed (on a stand) or follow (robot/base_pose from the bridge)
    initial_pose: zero       # zero, nominal or safe
    sim:
      timestep: 0.002
      gravity_compensation: true
      kp_scale: 1.0
      kd_scale: 1.0
