"""
Robot descriptions: load a robot's YAML description and build its MuJoCo model (MJCF).

A description (``robots/<name>.yaml``) lists the kinematic tree (bodies with a position and
``rpy`` orientation relative to their parent, at most one hinge each with axis, range,
effort and velocity limits and PD gains, a mass and simplified geometry), named sites, the
retargeting key points and kinematic mappings, and the straight, nominal and safe poses. A
second robot is a second description file; nothing else changes. Units: m, rad, kg, N m,
rad/s; REP-103 axes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
from simxr_sim.core.motion.rotations import euler_to_mat, mat_to_quat
from simxr_teleop.errors import RobotDescriptionError
import yaml


def _robots_dir() -> Path:
    """Return the folder of the shipped descriptions (source tree or package share)."""
    source = Path(__file__).resolve().parents[2] / 'robots'
    if source.is_dir():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('simxr_teleop')) / 'robots'
    except (ImportError, LookupError):
        return source


ROBOTS_DIR = _robots_dir()


@dataclass(frozen=True)
class JointSpec:
    """One hinge: axis in its body frame, range (rad), effort (N m), velocity (rad/s)."""

    name: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    effort: float
    velocity: float
    kp: float
    kd: float


@dataclass(frozen=True)
class GeomSpec:
    """A simplified collision-free geometry: capsule (fromto), box or sphere."""

    type: str  # noqa: A003 - the MJCF attribute name
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fromto: Optional[tuple[float, ...]] = None


@dataclass(frozen=True)
class BodySpec:
    """One link of the tree."""

    name: str
    parent: str
    pos: tuple[float, float, float]
    rpy: tuple[float, float, float]
    mass: float
    radius: float
    joint: Optional[JointSpec]
    geoms: tuple[GeomSpec, ...]


@dataclass(frozen=True)
class SiteSpec:
    """A named point fixed in a body frame."""

    name: str
    body: str
    pos: tuple[float, float, float]


@dataclass(frozen=True)
class KeyPointSpec:
    """A robot site matched to an avatar (SMPL) body by the retargeting."""

    name: str
    site: str
    body: str
    position_weight: float = 1.0
    orientation_weight: float = 0.0
    anchor_site: Optional[str] = None
    anchor_body: Optional[str] = None
    # Pelvis-like key points: (robot site a, robot site b, avatar body a, avatar body b)
    # whose distance ratio scales the absolute position.
    scale_from: Optional[tuple[str, str, str, str]] = None
    scale: Optional[float] = None  # explicit scale, overrides the measured one


@dataclass(frozen=True)
class MappingSpec:
    """A joint angle read off the avatar: ``offset + sign * angle``."""

    joint: str
    kind: str  # 'twist' or 'bend'
    bodies: tuple[str, ...]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    sign: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class RobotDescription:
    """A whole robot description (see the module docstring)."""

    name: str
    source: str
    height: float
    base: str
    bodies: tuple[BodySpec, ...]
    sites: tuple[SiteSpec, ...]
    key_points: tuple[KeyPointSpec, ...]
    mappings: tuple[MappingSpec, ...]
    straight_pose: dict[str, float] = field(default_factory=dict)
    nominal_pose: dict[str, float] = field(default_factory=dict)
    safe_pose: dict[str, float] = field(default_factory=dict)
    driven_joints: tuple[str, ...] = ()

    @property
    def joints(self) -> tuple[JointSpec, ...]:
        """Return every hinge, in body order."""
        return tuple(b.joint for b in self.bodies if b.joint is not None)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Return the names of every hinge, in body order."""
        return tuple(j.name for j in self.joints)

    def driven(self) -> tuple[JointSpec, ...]:
        """Return the joints the bridge commands, in description order."""
        if not self.driven_joints:
            return self.joints
        by_name = {j.name: j for j in self.joints}
        return tuple(by_name[n] for n in self.driven_joints)

    def pose_vector(self, pose: dict[str, float], names: tuple[str, ...]) -> np.ndarray:
        """Return a pose dict as a vector over ``names`` (missing joints: 0)."""
        return np.array([float(pose.get(n, 0.0)) for n in names])


def _vec(raw: Any, n: int, where: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in raw)
    except (TypeError, ValueError):
        raise RobotDescriptionError(f'{where} must be a list of {n} numbers, got {raw!r}')
    if len(values) != n:
        raise RobotDescriptionError(f'{where} must have {n} numbers, got {len(values)}')
    return values


def _require(raw: dict, key: str, where: str) -> Any:
    if key not in raw:
        raise RobotDescriptionError(f'{where} lacks the key {key!r}')
    return raw[key]


def _joint(raw: dict, where: str) -> JointSpec:
    lower, upper = _vec(_require(raw, 'range', where), 2, f'{where}.range')
    if not lower < upper:
        raise RobotDescriptionError(f'{where}.range must be [lower, upper] with lower < upper')
    velocity = float(_require(raw, 'velocity', where))
    effort = float(_require(raw, 'effort', where))
    if velocity <= 0 or effort <= 0:
        raise RobotDescriptionError(f'{where}: velocity and effort limits must be > 0')
    return JointSpec(name=str(_require(raw, 'name', where)),
                     axis=_vec(_require(raw, 'axis', where), 3, f'{where}.axis'),
                     lower=lower, upper=upper, effort=effort, velocity=velocity,
                     kp=float(raw.get('kp', 100.0)), kd=float(raw.get('kd', 2.0)))


def _geom(raw: dict, where: str) -> GeomSpec:
    kind = str(_require(raw, 'type', where))
    sizes = {'capsule': 1, 'sphere': 1, 'box': 3}
    if kind not in sizes:
        raise RobotDescriptionError(f'{where}.type must be one of {sorted(sizes)}')
    size = _vec(_require(raw, 'size', where), sizes[kind], f'{where}.size')
    fromto = None
    if kind == 'capsule':
        fromto = _vec(_require(raw, 'fromto', where), 6, f'{where}.fromto')
    return GeomSpec(type=kind, size=size, pos=_vec(raw.get('pos', (0, 0, 0)), 3, where),
                    fromto=fromto)


def parse_description(data: Any, source: str = '<description>') -> RobotDescription:
    """Validate a description mapping (as loaded from YAML) and return it."""
    if not isinstance(data, dict):
        raise RobotDescriptionError(f'{source}: a robot description must be a mapping')
    bodies = []
    for i, raw in enumerate(_require(data, 'bodies', source)):
        where = f'{source}: bodies[{i}]'
        joint = _joint(raw['joint'], f'{where}.joint') if raw.get('joint') else None
        bodies.append(BodySpec(
            name=str(_require(raw, 'name', where)), parent=str(_require(raw, 'parent', where)),
            pos=_vec(_require(raw, 'pos', where), 3, f'{where}.pos'),
            rpy=_vec(raw.get('rpy', (0, 0, 0)), 3, f'{where}.rpy'),
            mass=float(_require(raw, 'mass', where)), radius=float(raw.get('radius', 0.03)),
            joint=joint,
            geoms=tuple(_geom(g, f'{where}.geoms[{k}]')
                        for k, g in enumerate(raw.get('geoms') or ()))))
    names = [b.name for b in bodies]
    for b in bodies:
        if b.parent != 'world' and b.parent not in names[:names.index(b.name)]:
            raise RobotDescriptionError(
                f'{source}: body {b.name} has parent {b.parent!r}, which is not a body listed '
                'before it')
    sites = tuple(SiteSpec(name=str(s['name']), body=str(s['body']),
                           pos=_vec(s.get('pos', (0, 0, 0)), 3, f'{source}: site'))
                  for s in data.get('sites') or ())
    site_names = {s.name for s in sites}
    for s in sites:
        if s.body not in names:
            raise RobotDescriptionError(f'{source}: site {s.name} is on unknown body {s.body}')
    key_points = []
    for raw in _require(data, 'key_points', source):
        anchor = raw.get('anchor')
        scale_from = raw.get('scale_from')
        kp = KeyPointSpec(
            name=str(raw['name']), site=str(raw['site']), body=str(raw['body']),
            position_weight=float(raw.get('position_weight', 1.0)),
            orientation_weight=float(raw.get('orientation_weight', 0.0)),
            anchor_site=str(anchor[0]) if anchor else None,
            anchor_body=str(anchor[1]) if anchor else None,
            scale_from=tuple(str(v) for v in scale_from) if scale_from else None,
            scale=float(raw['scale']) if raw.get('scale') is not None else None)
        for site in (kp.site, kp.anchor_site, *(kp.scale_from or ())[:2]):
            if site is not None and site not in site_names:
                raise RobotDescriptionError(
                    f'{source}: key point {kp.name} names the unknown site {site!r}; '
                    f'sites: {sorted(site_names)}')
        key_points.append(kp)
    joint_names = [b.joint.name for b in bodies if b.joint]
    mappings = []
    for raw in data.get('mappings') or ():
        m = MappingSpec(joint=str(raw['joint']), kind=str(raw['kind']),
                        bodies=tuple(str(b) for b in raw['bodies']),
                        axis=_vec(raw.get('axis', (0, 0, 1)), 3, f'{source}: mapping axis'),
                        sign=float(raw.get('sign', 1.0)), offset=float(raw.get('offset', 0.0)))
        if m.kind not in ('twist', 'bend') or len(m.bodies) != (2 if m.kind == 'twist' else 3):
            raise RobotDescriptionError(
                f'{source}: mapping of {m.joint} must be kind twist (2 bodies) or bend (3)')
        mappings.append(m)
    poses = {}
    for key in ('straight_pose', 'nominal_pose', 'safe_pose'):
        pose = {str(k): float(v) for k, v in (data.get(key) or {}).items()}
        unknown = sorted(set(pose) - set(joint_names))
        if unknown:
            raise RobotDescriptionError(f'{source}: {key} names unknown joints {unknown}')
        poses[key] = pose
    driven = tuple(str(n) for n in data.get('driven_joints') or ())
    unknown = sorted(set(driven) - set(joint_names)) + sorted(
        {m.joint for m in mappings} - set(joint_names))
    if unknown:
        raise RobotDescriptionError(f'{source}: unknown joints {unknown} in driven_joints or '
                                    'mappings')
    return RobotDescription(
        name=str(_require(data, 'name', source)), source=str(data.get('source', '')),
        height=float(_require(data, 'height', source)), base=str(data.get('base', names[0])),
        bodies=tuple(bodies), sites=sites, key_points=tuple(key_points),
        mappings=tuple(mappings), driven_joints=driven, **poses)


def description_path(name_or_path: str) -> Path:
    """Return the file of a shipped description name (``g1_23dof``) or of a path."""
    path = Path(name_or_path).expanduser()
    if path.suffix in ('.yaml', '.yml'):
        return path
    return ROBOTS_DIR / f'{name_or_path}.yaml'


def available_robots() -> tuple[str, ...]:
    """Names of the descriptions shipped with the package."""
    return tuple(sorted(p.stem for p in ROBOTS_DIR.glob('*.yaml')))


def load_description(name_or_path: str) -> RobotDescription:
    """Load a robot description by shipped name or file path."""
    path = description_path(name_or_path)
    if not path.is_file():
        raise RobotDescriptionError(
            f'robot description {path} does not exist; shipped robots: '
            f'{", ".join(available_robots())}, or give a path to a .yaml file')
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise RobotDescriptionError(f'{path} is not valid YAML: {exc}') from None
    return parse_description(data, str(path))


def _fmt(values) -> str:
    return ' '.join(f'{float(v):.9g}' for v in values)


def _rpy_quat(rpy: tuple[float, float, float]) -> np.ndarray:
    """Return the wxyz quaternion of URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r))."""
    return mat_to_quat(euler_to_mat(np.asarray(rpy[::-1], dtype=np.float64), 'ZYX'))


@dataclass(frozen=True)
class ModelOptions:
    """How to build the MJCF of a description."""

    base: str = 'free'          # 'free' (free joint), 'mocap' (kinematic base) or 'fixed'
    actuators: bool = False     # one torque motor per hinge (ctrlrange = effort limit)
    floor: bool = False         # a visual floor plane (no contacts either way)
    timestep: float = 0.002     # s
    gravity: bool = True


def build_mjcf(desc: RobotDescription, options: ModelOptions = ModelOptions()) -> str:
    """Return the MJCF text of a description (geoms never collide: a kinematic stand-in)."""
    root = ET.Element('mujoco', model=desc.name)
    ET.SubElement(root, 'compiler', angle='radian', autolimits='true')
    ET.SubElement(root, 'option', timestep=f'{options.timestep:g}',
                  gravity='0 0 -9.81' if options.gravity else '0 0 0')
    default = ET.SubElement(root, 'default')
    ET.SubElement(default, 'geom', contype='0', conaffinity='0', rgba='0.75 0.75 0.8 1')
    ET.SubElement(default, 'joint', damping='0.5', armature='0.01')
    ET.SubElement(default, 'site', size='0.015', rgba='1 0.2 0.2 1', group='4')
    assets = ET.SubElement(root, 'asset')
    ET.SubElement(assets, 'texture', name='grid', type='2d', builtin='checker', width='256',
                  height='256', rgb1='0.3 0.35 0.4', rgb2='0.22 0.25 0.3')
    ET.SubElement(assets, 'material', name='grid', texture='grid', texrepeat='8 8')
    world = ET.SubElement(root, 'worldbody')
    ET.SubElement(world, 'light', pos='0 0 4', dir='0 0 -1', directional='true')
    if options.floor:
        ET.SubElement(world, 'geom', name='floor', type='plane', size='20 20 0.1',
                      material='grid')
    children: dict[str, list[BodySpec]] = {}
    for body in desc.bodies:
        children.setdefault(body.parent, []).append(body)
    elements = {'world': world}
    sites_by_body: dict[str, list[SiteSpec]] = {}
    for site in desc.sites:
        sites_by_body.setdefault(site.body, []).append(site)
    for body in desc.bodies:
        attrs = {'name': body.name, 'pos': _fmt(body.pos)}
        if any(body.rpy):
            attrs['quat'] = _fmt(_rpy_quat(body.rpy))
        if body.parent == 'world' and options.base == 'mocap':
            attrs['mocap'] = 'true'
        el = ET.SubElement(elements[body.parent], 'body', attrs)
        elements[body.name] = el
        if body.parent == 'world' and options.base == 'free':
            ET.SubElement(el, 'freejoint', name='base')
        if body.joint is not None:
            j = body.joint
            ET.SubElement(el, 'joint', name=j.name, type='hinge', axis=_fmt(j.axis),
                          range=_fmt((j.lower, j.upper)))
        geoms = [(g.type, g) for g in body.geoms]
        for child in children.get(body.name, []):
            if np.linalg.norm(child.pos) > 0.02:
                geoms.append(('bone', child))
        share = body.mass / max(len(geoms), 1)
        for kind, item in geoms:
            if kind == 'bone':
                ET.SubElement(el, 'geom', type='capsule', size=f'{body.radius:g}',
                              fromto=_fmt((0, 0, 0, *item.pos)), mass=f'{share:g}')
            elif kind == 'capsule':
                ET.SubElement(el, 'geom', type='capsule', size=_fmt(item.size),
                              fromto=_fmt(item.fromto), mass=f'{share:g}')
            else:
                ET.SubElement(el, 'geom', type=kind, size=_fmt(item.size), pos=_fmt(item.pos),
                              mass=f'{share:g}', rgba='0.3 0.3 0.35 1')
        if not geoms:
            ET.SubElement(el, 'inertial', pos='0 0 0', mass=f'{max(body.mass, 1e-3):g}',
                          diaginertia='1e-4 1e-4 1e-4')
        for site in sites_by_body.get(body.name, []):
            ET.SubElement(el, 'site', name=site.name, pos=_fmt(site.pos))
    if options.actuators:
        actuator = ET.SubElement(root, 'actuator')
        for j in desc.joints:
            ET.SubElement(actuator, 'motor', name=j.name, joint=j.name,
                          ctrlrange=_fmt((-j.effort, j.effort)))
    return ET.tostring(root, encoding='unicode')


def build_model(desc: RobotDescription,
                options: ModelOptions = ModelOptions()) -> mujoco.MjModel:
    """Compile a description into a MuJoCo model."""
    try:
        return mujoco.MjModel.from_xml_string(build_mjcf(desc, options))
    except ValueError as exc:
        raise RobotDescriptionError(f'robot {desc.name}: MuJoCo rejects the model: {exc}')


@dataclass(frozen=True)
class JointIndex:
    """Where each description joint lives in a compiled model."""

    names: tuple[str, ...]
    qpos: np.ndarray   # qpos address of each joint
    dof: np.ndarray    # dof address of each joint
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    kp: np.ndarray
    kd: np.ndarray


def joint_index(model: mujoco.MjModel, joints: tuple[JointSpec, ...]) -> JointIndex:
    """Return the model addresses and limits of ``joints``."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j.name) for j in joints]
    return JointIndex(
        names=tuple(j.name for j in joints),
        qpos=np.array([model.jnt_qposadr[i] for i in ids]),
        dof=np.array([model.jnt_dofadr[i] for i in ids]),
        lower=np.array([j.lower for j in joints]), upper=np.array([j.upper for j in joints]),
        velocity=np.array([j.velocity for j in joints]),
        effort=np.array([j.effort for j in joints]),
        kp=np.array([j.kp for j in joints]), kd=np.array([j.kd for j in joints]))
