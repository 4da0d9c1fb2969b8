"""ROS-free core of simxr_data: scene, fisheye renderer, randomization, dataset writer."""
