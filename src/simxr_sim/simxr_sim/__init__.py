"""The MuJoCo SMPL humanoid, the motion library and the simulation node."""
