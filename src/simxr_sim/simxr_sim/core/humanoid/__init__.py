"""The SMPL-structured MuJoCo humanoid: constants, model builder and named accessors."""
