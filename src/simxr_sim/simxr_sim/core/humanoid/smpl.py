"""
Constants of the SMPL-structured humanoid at the neutral (mean) shape.

Figures are the public ones of PHC's ``smpl_humanoid.xml`` and SMPLSim, re-expressed in
REP-103 axes (Z up, X forward, Y left). The source is Y-up with x = the subject's left and
z = forward; a source vector (x, y, z)_yup becomes (z, x, y)_zup here.

Every table is indexed in SMPL body order (``BODY_NAMES``). Lengths are metres, masses
kilograms, angles radians, gains N m / rad and N m s / rad, torques N m.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

NUM_BODIES: Final = 24
NUM_ACTUATED_BODIES: Final = 23
HINGES_PER_BODY: Final = 3
NUM_DOF: Final = NUM_ACTUATED_BODIES * HINGES_PER_BODY  # 69 actuated hinges

BODY_NAMES: Final[tuple[str, ...]] = (
    'Pelvis', 'L_Hip', 'R_Hip', 'Torso', 'L_Knee', 'R_Knee', 'Spine', 'L_Ankle', 'R_Ankle',
    'Chest', 'L_Toe', 'R_Toe', 'Neck', 'L_Thorax', 'R_Thorax', 'Head', 'L_Shoulder',
    'R_Shoulder', 'L_Elbow', 'R_Elbow', 'L_Wrist', 'R_Wrist', 'L_Hand', 'R_Hand',
)
PARENTS: Final[tuple[int, ...]] = (
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21,
)
# Suffixes of the three hinges of each actuated body, in kinematic order (outermost first):
# the local rotation of a body is Rx(q_x) @ Ry(q_y) @ Rz(q_z) (intrinsic XYZ), axes of the
# body frame, which is world-aligned in the rest pose.
HINGE_AXES: Final[tuple[str, ...]] = ('x', 'y', 'z')


def _yup_to_zup(v: tuple[float, float, float]) -> tuple[float, float, float]:
    """Map a Y-up source vector (x left, y up, z forward) to REP-103 (x fwd, y left, z up)."""
    return (v[2], v[0], v[1])


_OFFSETS_YUP = (
    (-0.0018, -0.2233, 0.0282), (0.0695, -0.0914, -0.0068), (-0.0677, -0.0905, -0.0043),
    (-0.0025, 0.1090, -0.0267), (0.0343, -0.3752, -0.0045), (-0.0383, -0.3826, -0.0089),
    (0.0055, 0.1352, 0.0011), (-0.0136, -0.3980, -0.0437), (0.0158, -0.3984, -0.0423),
    (0.0015, 0.0529, 0.0254), (0.0264, -0.0558, 0.1193), (-0.0254, -0.0481, 0.1233),
    (-0.0028, 0.2139, -0.0429), (0.0788, 0.1217, -0.0341), (-0.0818, 0.1188, -0.0386),
    (0.0052, 0.0650, 0.0513), (0.0910, 0.0305, -0.0089), (-0.0960, 0.0326, -0.0091),
    (0.2596, -0.0128, -0.0275), (-0.2537, -0.0133, -0.0214), (0.2492, 0.0090, -0.0012),
    (-0.2553, 0.0078, -0.0056), (0.0840, -0.0082, -0.0149), (-0.0846, -0.0061, -0.0103),
)
# Offset of each body's origin from its parent's origin in the rest pose (m, Z up). The
# pelvis entry is its offset from the SMPL model origin; the humanoid places the pelvis at
# REST_PELVIS_HEIGHT instead.
OFFSETS: Final = np.array([_yup_to_zup(v) for v in _OFFSETS_YUP], dtype=np.float64)

# Geometry per body: (kind, size). Capsules ('capsule', radius) run along CAPSULE_SPANS;
# spheres ('sphere', radius) sit on the body origin; boxes ('box', half-extents in m, the
# source's MuJoCo half-sizes converted to Z-up) are centred at BOX_CENTRES.
GEOMS: Final[tuple[tuple[str, tuple[float, ...]], ...]] = (
    ('sphere', (0.0942,)),
    ('capsule', (0.0615,)), ('capsule', (0.0606,)), ('capsule', (0.0769,)),
    ('capsule', (0.0541,)), ('capsule', (0.0541,)), ('capsule', (0.0755,)),
    ('box', _yup_to_zup((0.0483, 0.0464, 0.0850))),
    ('box', _yup_to_zup((0.0483, 0.0478, 0.0865))),
    ('capsule', (0.1002,)),
    ('box', _yup_to_zup((0.0478, 0.0200, 0.0496))),
    ('box', _yup_to_zup((0.0479, 0.0216, 0.0493))),
    ('capsule', (0.0436,)), ('capsule', (0.0521,)), ('capsule', (0.0511,)),
    ('sphere', (0.1011,)),
    ('capsule', (0.0517,)), ('capsule', (0.0531,)), ('capsule', (0.0405,)),
    ('capsule', (0.0408,)), ('capsule', (0.0318,)), ('capsule', (0.0326,)),
    ('box', _yup_to_zup((0.0585, 0.0158, 0.0538))),
    ('box', _yup_to_zup((0.0569, 0.0164, 0.0546))),
)
# Box centres in the body frame (m, Z up), as in the source.
BOX_CENTRES: Final[dict[str, tuple[float, float, float]]] = {
    'L_Ankle': _yup_to_zup((0.0233, -0.0239, 0.0242)),
    'R_Ankle': _yup_to_zup((-0.0212, -0.0174, 0.0256)),
    'L_Toe': _yup_to_zup((-0.0030, 0.0055, 0.0248)),
    'R_Toe': _yup_to_zup((0.0042, 0.0045, 0.0227)),
    'L_Hand': _yup_to_zup((0.0493, 0.0010, -0.0058)),
    'R_Hand': _yup_to_zup((-0.0462, -0.0009, -0.0079)),
}
# A capsule's segment runs from f0 * c to f1 * c, where c is the mean of its children's
# offsets (PHC's choice): spine capsules are nearly spheres in the middle of the segment,
# limb capsules cover 20-80 % of the bone.
_SPINE_SPAN = (0.45, 0.55)
_LIMB_SPAN = (0.2, 0.8)
CAPSULE_SPANS: Final[dict[str, tuple[float, float]]] = {
    name: (_SPINE_SPAN if name in ('Torso', 'Spine', 'Chest') else _LIMB_SPAN)
    for name, (kind, _) in zip(BODY_NAMES, GEOMS) if kind == 'capsule'
}
MASSES: Final = np.array([
    16.21, 7.47, 7.34, 4.40, 3.55, 3.55, 3.90, 0.68, 0.69, 9.60, 0.16, 0.17, 0.65, 1.09, 1.06,
    4.33, 1.90, 1.98, 1.05, 1.09, 0.30, 0.32, 0.16, 0.17,
])

_D = math.radians
# Hinge ranges per actuated body, (x, y, z) half-ranges in radians (symmetric limits). The
# source gives them on its own x/y/z axes; mapped to Z-up axes by the same permutation.
_RANGES_SRC = {
    'L_Hip': (90, 90, 90), 'R_Hip': (90, 90, 90), 'Torso': (60, 60, 60),
    'L_Knee': (180, 5.6, 5.6), 'R_Knee': (180, 5.6, 5.6), 'Spine': (60, 60, 60),
    'L_Ankle': (90, 90, 90), 'R_Ankle': (90, 90, 90), 'Chest': (60, 60, 60),
    'L_Toe': (90, 45, 45), 'R_Toe': (90, 45, 45), 'Neck': (180, 180, 180),
    'L_Thorax': (180, 180, 180), 'R_Thorax': (180, 180, 180), 'Head': (90, 90, 90),
    'L_Shoulder': (180, 180, 180), 'R_Shoulder': (180, 180, 180),
    'L_Elbow': (720, 720, 720), 'R_Elbow': (720, 720, 720),
    'L_Wrist': (180, 180, 180), 'R_Wrist': (180, 180, 180),
    'L_Hand': (180, 180, 180), 'R_Hand': (180, 180, 180),
}
# Source axis order is (x_yup, y_yup, z_yup) = (y_zup, z_zup, x_zup): so the Z-up range for
# axis x is the source z range, y the source x range, z the source y range.
JOINT_RANGES: Final = np.array(
    [[_D(r[2]), _D(r[0]), _D(r[1])] for r in (_RANGES_SRC[n] for n in BODY_NAMES[1:])])

_GAINS = {
    'Hip': (800.0, 80.0), 'Knee': (800.0, 80.0), 'Ankle': (800.0, 80.0), 'Toe': (500.0, 50.0),
    'Torso': (1000.0, 100.0), 'Spine': (1000.0, 100.0), 'Chest': (1000.0, 100.0),
    'Neck': (500.0, 50.0), 'Head': (500.0, 50.0), 'Thorax': (500.0, 50.0),
    'Shoulder': (500.0, 50.0), 'Elbow': (500.0, 50.0), 'Wrist': (300.0, 30.0),
    'Hand': (300.0, 30.0),
}
_TORQUE_LIMITS = {
    'Hip': 500.0, 'Knee': 500.0, 'Ankle': 500.0, 'Toe': 500.0, 'Torso': 500.0,
    'Spine': 500.0, 'Chest': 500.0, 'Neck': 250.0, 'Head': 250.0, 'Thorax': 250.0,
    'Shoulder': 250.0, 'Elbow': 250.0, 'Wrist': 150.0, 'Hand': 150.0,
}


def _kind(name: str) -> str:
    return name.split('_')[-1]


# Per actuated body (23 rows): proportional and derivative gains, and the torque limit.
KP: Final = np.array([_GAINS[_kind(n)][0] for n in BODY_NAMES[1:]])
KD: Final = np.array([_GAINS[_kind(n)][1] for n in BODY_NAMES[1:]])
TORQUE_LIMIT: Final = np.array([_TORQUE_LIMITS[_kind(n)] for n in BODY_NAMES[1:]])

# Pairs of bodies whose geoms may not collide (neighbours that overlap by construction),
# besides MuJoCo's automatic parent-child exclusion.
# These are the source's 10 pairs; parent-child pairs are excluded by MuJoCo already.
CONTACT_EXCLUSIONS: Final[tuple[tuple[str, str], ...]] = (
    ('Torso', 'Chest'), ('Head', 'Chest'), ('R_Knee', 'R_Toe'), ('R_Knee', 'L_Ankle'),
    ('R_Knee', 'L_Toe'), ('L_Knee', 'L_Toe'), ('L_Knee', 'R_Ankle'), ('L_Knee', 'R_Toe'),
    ('L_Shoulder', 'Chest'), ('R_Shoulder', 'Chest'),
)

FOOT_BODIES: Final = ('L_Ankle', 'R_Ankle', 'L_Toe', 'R_Toe')
HEAD_BODY: Final = 'Head'
# The 11 joints the paper's metrics use (head, shoulders, elbows, wrists, knees, ankles).
METRIC_BODIES: Final = (
    'Head', 'L_Shoulder', 'R_Shoulder', 'L_Elbow', 'R_Elbow', 'L_Wrist', 'R_Wrist',
    'L_Knee', 'R_Knee', 'L_Ankle', 'R_Ankle',
)


def body_index(name: str) -> int:
    """Return the SMPL index of a body, with an error that lists the valid names."""
    try:
        return BODY_NAMES.index(name)
    except ValueError:
        raise KeyError(f'unknown SMPL body {name!r}; valid names: {", ".join(BODY_NAMES)}')


def hinge_name(body: str, axis: str) -> str:
    """Name of one hinge joint of the MuJoCo humanoid, e.g. ``L_Knee_x``."""
    return f'{body}_{axis}'


HINGE_NAMES: Final[tuple[str, ...]] = tuple(
    hinge_name(b, a) for b in BODY_NAMES[1:] for a in HINGE_AXES)


def rest_body_offsets_from_pelvis() -> np.ndarray:
    """Positions (24, 3) of the body origins in the rest (T-)pose relative to the pelvis (m)."""
    pos = np.zeros((NUM_BODIES, 3))
    for i in range(1, NUM_BODIES):
        pos[i] = pos[PARENTS[i]] + OFFSETS[i]
    return pos


def _lowest_geom_point() -> float:
    """Lowest point of any geom in the rest pose, relative to the pelvis origin (m)."""
    pos = rest_body_offsets_from_pelvis()
    lowest = 0.0
    for i, (name, (kind, size)) in enumerate(zip(BODY_NAMES, GEOMS)):
        if kind == 'box':
            bottom = pos[i, 2] + BOX_CENTRES[name][2] - size[2]
        elif kind == 'sphere':
            bottom = pos[i, 2] - size[0]
        else:
            children = [c for c in range(NUM_BODIES) if PARENTS[c] == i]
            tip = np.mean(OFFSETS[children], axis=0)
            f0, f1 = CAPSULE_SPANS[name]
            bottom = pos[i, 2] + min(f0 * tip[2], f1 * tip[2]) - size[0]
        lowest = min(lowest, bottom)
    return lowest


# Pelvis height (m) in the rest pose at which the lowest foot box just touches the floor
# (about 0.937 m; the left foot is 1.8 mm higher than the right one in the mean shape).
REST_PELVIS_HEIGHT: Final = -_lowest_geom_point()
