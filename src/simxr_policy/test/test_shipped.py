"""The shipped checkpoints: the default imitator, and the teachers the shipped policies name."""

from pathlib import Path

import pytest
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.imitator import Imitator
from simxr_policy.core.shipped import resolve_imitator, shipped_checkpoint
from simxr_policy.core.student.kinpoly import SHIPPED_KINPOLY
from simxr_policy.core.student.policy import SHIPPED_STUDENTS


def test_an_imitator_resolves_by_default_by_shipped_name_or_by_path(tmp_path):
    assert resolve_imitator('') == shipped_checkpoint()
    assert resolve_imitator(shipped_checkpoint().name) == shipped_checkpoint()
    elsewhere = tmp_path / 'run' / 'last.safetensors'
    assert resolve_imitator(str(elsewhere)) == elsewhere
    assert resolve_imitator('no_such.safetensors') == Path('no_such.safetensors')


@pytest.mark.parametrize('name', sorted({**SHIPPED_STUDENTS, **SHIPPED_KINPOLY}.values()))
def test_every_shipped_policy_names_a_shipped_teacher_that_loads(name):
    teacher = ckpt.load(shipped_checkpoint(name)).meta['teacher']
    path = resolve_imitator(teacher)
    assert path.parent == shipped_checkpoint().parent, (name, teacher)
    Imitator.load(path)
