"""scripts/setup.sh fails with clear, actionable errors on bad set-up states."""

import os
from pathlib import Path
import subprocess

import pytest

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / 'scripts' / 'setup.sh'


def _run_setup(env_overrides: dict[str, str]) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith('VIRTUAL_ENV')}
    env.update(env_overrides)
    return subprocess.run(['bash', str(SETUP)], env=env, capture_output=True, text=True,
                          timeout=300)


def _fake_python(tmp_path: Path, version: str) -> Path:
    fake = tmp_path / f'python{version}'
    fake.write_text('#!/bin/sh\necho %s\n' % version)
    fake.chmod(0o755)
    return fake


def test_wrong_python_version_is_named(tmp_path):
    result = _run_setup({'SIMXR_VENV': str(tmp_path / 'venv'),
                         'PYTHON': str(_fake_python(tmp_path, '3.9'))})
    assert result.returncode != 0
    assert 'is Python 3.9' in result.stderr
    assert 'CPython 3.11' in result.stderr and 'PYTHON=' in result.stderr
    assert not (tmp_path / 'venv').exists()


def test_broken_venv_is_recreated_not_trusted(tmp_path):
    venv = tmp_path / 'venv'
    (venv / 'bin').mkdir(parents=True)
    (venv / 'bin' / 'python').write_text('#!/bin/sh\nexit 1\n')
    (venv / 'bin' / 'python').chmod(0o755)
    result = _run_setup({'SIMXR_VENV': str(venv),
                         'PYTHON': str(_fake_python(tmp_path, '3.10'))})
    assert 'is broken' in result.stderr
    assert 'is Python 3.10' in result.stderr


@pytest.mark.slow
def test_unreachable_registry_is_reported(tmp_path):
    # A fresh venv whose pip sees no local wheels and an index on a closed local port.
    result = _run_setup({
        'SIMXR_VENV': str(tmp_path / 'venv'),
        'PIP_CONFIG_FILE': os.devnull,
        'PIP_INDEX_URL': 'http://127.0.0.1:9/simple',
        'PIP_NO_CACHE_DIR': '1',
        'PIP_RETRIES': '0',
        'PIP_TIMEOUT': '2',
    })
    assert result.returncode != 0
    assert 'could not fetch the pinned packages' in result.stderr
    assert 'rerun' in result.stderr
