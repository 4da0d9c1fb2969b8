"""No ``core/`` module imports rclpy or ROS message packages, statically or at import time."""

import ast
from pathlib import Path
import subprocess
import sys

SRC = Path(__file__).resolve().parents[1] / 'src'
FORBIDDEN_ROOTS = ('rclpy', 'rosidl_runtime_py', 'launch', 'launch_ros')
FORBIDDEN_SUFFIXES = ('_msgs', '_srvs', '_interfaces')


def _core_modules() -> list[Path]:
    return sorted(p for p in SRC.glob('*/*/core/**/*.py'))


def _forbidden(module: str) -> bool:
    root = module.split('.')[0]
    return root in FORBIDDEN_ROOTS or root.endswith(FORBIDDEN_SUFFIXES)


def _imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif (isinstance(node, ast.Call) and getattr(node.func, 'attr', '') == 'import_module'
              and node.args and isinstance(node.args[0], ast.Constant)):
            names.add(str(node.args[0].value))
    return names


def test_every_package_has_a_core():
    packages = [p for p in SRC.iterdir() if (p / 'setup.py').exists()]
    assert packages, 'no ament_python packages found under src/'
    for package in packages:
        assert (package / package.name / 'core' / '__init__.py').exists(), package.name
        assert (package / package.name / 'nodes' / '__init__.py').exists(), package.name


def test_core_sources_import_no_ros():
    offenders = [f'{path.relative_to(SRC)} imports {name}'
                 for path in _core_modules() for name in _imported_modules(path)
                 if _forbidden(name)]
    assert not offenders, 'core/ must stay ROS-free:\n' + '\n'.join(offenders)


def test_importing_all_cores_loads_no_rclpy():
    modules = ['.'.join(p.relative_to(p.parents[len(p.relative_to(SRC).parts) - 2]).with_suffix(
        '').parts).removesuffix('.__init__') for p in _core_modules()]
    script = (
        'import importlib, sys\n'
        f'for name in {modules!r}:\n'
        '    importlib.import_module(name)\n'
        'bad = sorted(m for m in sys.modules if m.split(".")[0] == "rclpy")\n'
        'print(",".join(bad))\n')
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == '', f'core imports loaded: {result.stdout}'


def test_the_purity_check_catches_an_offender(tmp_path):
    offender = tmp_path / 'bad.py'
    offender.write_text('import numpy\nfrom rclpy.node import Node\nimport sensor_msgs.msg\n')
    found = {n for n in _imported_modules(offender) if _forbidden(n)}
    assert found == {'rclpy.node', 'sensor_msgs.msg'}
