"""
Robot descriptions: a robot's YAML description, read and checked into frozen data.

A description (``robots/<name>.yaml``) lists the kinematic tree (bodies with a position and
``rpy`` orientation relative to their parent, at most one hinge each with axis, range,
effort and velocity limits and PD gains, a mass and simplified geometry), named sites, the
retargeting key points and kinematic mappings, and the straight, nominal and safe poses. A
second robot is a second description file; nothing else changes. Units: m, rad, kg, N m,
rad/s; REP-103 axes. ``core/robot_model.py`` builds the MuJoCo model of a description.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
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
