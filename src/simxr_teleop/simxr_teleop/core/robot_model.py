"""
A robot description's MuJoCo model: the MJCF text, the compiled model, where its joints live.

The geoms never collide: the model is a kinematic stand-in for retargeting and for the
simulated robot's joint-level tracking (``core/sim_robot.py``), not a contact simulation.
Units: m, rad, kg, N m, rad/s; REP-103 axes, URDF ``rpy`` for body orientations.
"""

from __future__ import annotations

from dataclasses import dataclass
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
from simxr_sim.core.motion.rotations import euler_to_mat, mat_to_quat
from simxr_teleop.core.robot import BodySpec, JointSpec, RobotDescription, SiteSpec
from simxr_teleop.errors import RobotDescriptionError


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
