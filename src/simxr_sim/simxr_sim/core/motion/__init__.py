"""
The motion library: one motion format, kinematics, importers, cleanup and a generator.

Typical use::

    from simxr_sim.core import motion as mo
    m = mo.import_bvh('clip.bvh')            # or mo.load_amass(...), mo.generate(...)
    m = mo.resample(m, 30.0)
    qpos, qvel = mo.sim_state(m, 0)           # reset a MuJoCo humanoid onto frame 0
    mo.save(m, 'clip.npz'); m = mo.load('clip.npz')
"""

from simxr_sim.errors import AmassError, BvhError, MotionError, MotionFormatError, RetargetError

from .amass import amass_to_motion, load_amass
from .bvh import Bvh, BvhJoint, format_bvh, parse_bvh, read_bvh, write_bvh
from .cleanup import FootSkateConfig, reduce_foot_skate
from .export import motion_to_bvh
from .grounding import ground_stance, StanceGroundingConfig
from .importers import import_bvh, import_motion
from .metrics import foot_stats, FootStats
from .motion import (
    fk, FORMAT_VERSION, ground_align, hinge_angles, hinge_velocities, hinges_to_quats,
    load, Motion, qpos, quats_to_hinges, qvel, resample, rest_motion, save, sim_state,
    velocities,
)
from .procedural import generate, KINDS, ProceduralConfig
from .retarget import (
    BANDAI_MAP, GENERIC_MAP, JOINT_MAPS, retarget_bvh, retarget_bvh_detailed, RetargetConfig,
    RetargetResult, SMPL_MAP,
)

__all__ = [
    'amass_to_motion', 'AmassError', 'BANDAI_MAP', 'Bvh', 'BvhError', 'BvhJoint', 'fk',
    'FootSkateConfig', 'foot_stats', 'FootStats', 'format_bvh', 'FORMAT_VERSION', 'generate',
    'GENERIC_MAP', 'ground_align', 'ground_stance', 'hinge_angles', 'hinge_velocities',
    'hinges_to_quats',
    'import_bvh', 'import_motion', 'JOINT_MAPS', 'KINDS', 'load', 'load_amass', 'Motion',
    'MotionError', 'MotionFormatError', 'motion_to_bvh', 'parse_bvh', 'ProceduralConfig',
    'qpos', 'quats_to_hinges', 'qvel', 'read_bvh', 'reduce_foot_skate', 'resample',
    'rest_motion', 'retarget_bvh', 'retarget_bvh_detailed', 'RetargetConfig',
    'RetargetError', 'RetargetResult', 'save', 'sim_state', 'SMPL_MAP', 'StanceGroundingConfig',
    'velocities',
    'write_bvh',
]
