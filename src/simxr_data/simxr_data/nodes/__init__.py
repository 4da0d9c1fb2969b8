"""ROS nodes of simxr_data (none yet: datasets are written offline by ``simxr dataset``)."""
