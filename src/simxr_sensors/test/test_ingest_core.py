"""The ingestion node's core pieces: twist, latency statistics, calibration runs, reports."""

from collections import Counter
import math

import numpy as np
import pytest
from simxr_sensors.core.calibration import CalibrationConfig
from simxr_sensors.core.calibration_session import CalibrationSession
from simxr_sensors.core.ingest import problem_message, ProblemTracker
from simxr_sensors.core.latency import LatencyStats
from simxr_sensors.core.rig_file import find_rig
from simxr_sensors.core.twist import TwistEstimator
from simxr_sensors.errors import CalibrationError

MS = 1_000_000
Q = np.array([1.0, 0.0, 0.0, 0.0])


def yaw(angle):
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def test_twist_by_finite_differences():
    twist = TwistEstimator()
    linear, angular = twist.update(0, np.zeros(3), Q)
    assert not linear.any() and not angular.any()  # no previous pose
    linear, angular = twist.update(100 * MS, np.array([0.09, 0.0, 0.0]), yaw(0.06))
    assert linear == pytest.approx([0.9, 0.0, 0.0])
    assert angular == pytest.approx([0.0, 0.0, 0.6])
    linear, _ = twist.update(100 * MS, np.array([5.0, 0.0, 0.0]), Q)  # stamp did not increase
    assert not linear.any()
    twist.reset()
    assert not twist.update(200 * MS, np.ones(3), Q)[0].any()


def test_twist_near_a_half_turn_keeps_its_axis():
    twist = TwistEstimator()
    twist.update(0, np.zeros(3), Q)
    _, angular = twist.update(1_000 * MS, np.zeros(3), yaw(math.pi - 1e-4))
    assert angular == pytest.approx([0.0, 0.0, math.pi - 1e-4], abs=1e-6)


def test_latency_percentiles_in_ms_over_the_window():
    stats = LatencyStats(('a', 'b'), window=100)
    for i in range(200):
        stats.add('a', i / 1000.0)  # only the last 100: 100..199 ms
    summary = stats.summary()
    assert set(summary) == {'a'}  # no samples of b yet
    p50, p99, n = summary['a']
    assert n == 100 and p50 == pytest.approx(149.5) and p99 == pytest.approx(198.01)
    with pytest.raises(KeyError):
        stats.add('c', 0.1)


def _standing(session, start_ns, n=40, z=1.7):
    outcome = None
    for i in range(n):
        outcome = session.add_pose(start_ns + i * 33 * MS, np.array([0.0, 0.0, z]), Q) or outcome
    return outcome


def test_calibration_run_finishes_and_saves(tmp_path):
    cfg = CalibrationConfig(directory=str(tmp_path), user='ana', session='s1')
    session = CalibrationSession(cfg, find_rig('quest2'))
    assert _standing(session, 0) is None  # no run: poses are ignored
    session.start(now=0.0)
    with pytest.raises(CalibrationError, match='already running'):
        session.start(now=0.0)
    outcome = _standing(session, 10_000 * MS)
    assert outcome.ok and outcome.message.startswith('calibrated: floor offset')
    assert outcome.result.user == 'ana' and outcome.path.endswith('s1.yaml')
    assert not session.active


def test_calibration_run_times_out_at_its_deadline():
    session = CalibrationSession(CalibrationConfig(timeout_s=2.0), find_rig('quest2'))
    session.start(now=100.0)
    assert session.poll(101.9) is None and session.active
    outcome = session.poll(102.1)
    assert not outcome.ok and 'no still period within the timeout' in outcome.message
    assert not session.active and session.poll(200.0) is None
    session.start(now=200.0, timeout_s=0.5)  # the request's timeout wins over the config's
    assert session.poll(200.6) is not None


def test_problems_are_those_since_the_last_report():
    tracker = ProblemTracker(now=0.0)
    rejected = Counter({('pose', 'nan'): 2})
    rate, new = tracker.update(2.0, 60, rejected, Counter({'stale_pose': 1}))
    assert rate == pytest.approx(30.0)
    ok, message = problem_message(new)
    assert not ok and message.startswith('headset pose stale')
    assert 'pose.nan x2' in message and 'sync.stale_pose x1' in message
    _, new = tracker.update(3.0, 90, rejected, Counter({'stale_pose': 1}))
    assert problem_message(new) == (True, 'ok')
