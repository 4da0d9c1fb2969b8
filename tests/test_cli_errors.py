"""
Every ``simxr`` subcommand answers bad input with one line on stderr and exit status 2.

Each case runs in its own process (``helpers/cli_cases.py`` forks one per command line after
importing the command line once) on input made here: garbage and truncated BVH, NaN frames,
npz files with the wrong keys or no zip at all, unknown procedural kinds, video and image
names without an extension, files and folders that do not exist. The subcommands come from
the installed entry points: a new one without a case here fails the test.
"""

import json
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from simxr_bringup.cli import build_parser

HELPER = Path(__file__).resolve().parent / 'helpers' / 'cli_cases.py'
# Subcommands that take no input to get wrong.
NO_INPUT = {'dataset rigs'}

BAD_INPUT = [
    ['launch', 'missing.yaml'],
    ['launch', 'junk.yaml'],
    ['demo', '--clip', 'junk.bvh', '--out', 'out/demo'],
    ['demo', '--clip', 'no_such_clip', '--out', 'out/demo'],
    ['demo', '--policy', 'missing.safetensors', '--out', 'out/demo'],
    ['motion', 'import', 'junk.bvh', '-o', 'out/a.npz'],
    ['motion', 'import', 'nan.bvh', '-o', 'out/a.npz'],
    ['motion', 'import', 'short.bvh', '-o', 'out/a.npz'],
    ['motion', 'import', 'procedural:jog', '-o', 'out/a.npz'],
    ['motion', 'import', 'procedural:walk:inf', '-o', 'out/a.npz'],
    ['motion', 'import', 'emptydir', '-o', 'out/lib'],
    ['motion', 'inspect', 'wrong_keys.npz'],
    ['motion', 'inspect', 'text.npz'],
    ['motion', 'inspect', 'missing.npz'],
    ['motion', 'inspect', '@missing.txt'],
    ['motion', 'preview', 'procedural:walk:1', '-o', 'out/preview'],
    ['motion', 'preview', 'junk.bvh', '-o', 'out/preview.mp4'],
    ['bag', 'play', 'missing_bag'],
    ['bag', 'info', 'missing_bag'],
    ['bag', 'repair', 'missing_bag'],
    ['bag', 'record', '-o', 'out/bag'],
    ['dataset', 'generate', 'junk.bvh', '-o', 'out/data'],
    ['dataset', 'generate', 'procedural:walk:1', '--rig', 'no_such_rig', '-o', 'out/data'],
    ['dataset', 'preview', 'procedural:walk:1', '-o', 'out/sheet'],
    ['dataset', 'preview', 'nan.bvh', '-o', 'out/sheet.png'],
    ['dataset', 'inspect', 'emptydir'],
    ['dataset', 'verify', 'missing_dataset'],
    ['train', 'imitator', '--config', 'missing.yaml'],
    ['train', 'imitator', '--config', 'junk.yaml'],
    ['train', 'export', 'missing.safetensors', '-o', 'out/x.safetensors'],
    ['train', 'track', '--motions', 'missing.npz', '--out', 'out/demos'],
    ['train', 'track', '--motions', 'procedural:walk:1', '--out', 'out/demos', '--set',
     'num_samples=1'],
    ['train', 'student', '--config', 'junk.yaml'],
    ['train', 'kinpoly', '--config', 'junk.yaml'],
    ['train', 'export-kinpoly', 'missing.safetensors', '-o', 'out/x.safetensors'],
    ['eval', 'bags', 'missing_dataset', '--policy', 'pd_baseline', '--out', 'out/eval_bags'],
    ['eval', 'bags', 'emptydir', '--policy', 'pd_baseline', '--out', 'out/eval_bags'],
    ['eval', 'bags', 'emptydir', '--policy', 'pd_baseline', '--graph', '--out', 'out/eval_bags'],
    ['eval', 'bags', 'emptydir', '--graph', '--video', '1', '--out', 'out/eval_bags'],
    ['eval', 'imitator', '--motions', 'junk.bvh', '--out', 'out/eval'],
    ['eval', 'imitator', '--motions', 'text.txt', '--out', 'out/eval'],
    ['eval', 'imitator', '--checkpoint', 'junk.yaml', '--out', 'out/eval'],
    ['teleop', 'preview', '-o', 'out/preview'],
    ['teleop', 'preview', '--motion', 'short.bvh', '-o', 'out/preview.mp4'],
    ['teleop', 'estop', '--bridge', '/no_such_bridge', '--timeout', '0.5'],
    ['viz', '--mcap', 'no_such_folder/run.mcap'],
    ['viz', '--mcap', 'junk.yaml'],
    ['viz', '--port', '70000'],
]

NAN_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  End Site
  {
    OFFSET 0 10 0
  }
}
MOTION
Frames: 2
Frame Time: 0.033333
0 90 0 0 0 0
nan 90 0 inf 0 0
"""


def leaf_commands() -> set[str]:
    """Return every installed subcommand as 'cmd' or 'cmd sub' (aliases once)."""
    top = build_parser()._subparsers._group_actions[0]
    seen, leaves = set(), set()
    for name, parser in top.choices.items():
        if id(parser) in seen:   # an alias (data = dataset)
            continue
        seen.add(id(parser))
        subs = [a for a in parser._actions if a.__class__.__name__ == '_SubParsersAction']
        leaves |= {f'{name} {s}' for s in subs[0].choices} if subs else {name}
    return leaves


def _command(argv: list[str]) -> str:
    return ' '.join(argv[:2]) if ' '.join(argv[:2]) in leaf_commands() else argv[0]


@pytest.fixture(scope='module')
def results(tmp_path_factory) -> dict[tuple[str, ...], dict]:
    """Run every case once, in a folder holding the bad input files."""
    root = tmp_path_factory.mktemp('bad_input')
    (root / 'junk.bvh').write_text('hello')
    (root / 'nan.bvh').write_text(NAN_BVH)
    (root / 'short.bvh').write_text(NAN_BVH[:70])
    (root / 'text.npz').write_text('hello')
    (root / 'text.txt').write_text('hello')
    (root / 'junk.yaml').write_text('just a string\n')
    np.savez(root / 'wrong_keys.npz', something=np.zeros(3))
    (root / 'emptydir').mkdir()
    done = subprocess.run([sys.executable, str(HELPER)], input=json.dumps(BAD_INPUT),
                          capture_output=True, text=True, cwd=root, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return {tuple(r['argv']): r for r in json.loads(done.stdout)}


def test_every_subcommand_has_a_bad_input_case():
    covered = {_command(argv) for argv in BAD_INPUT}
    assert leaf_commands() - NO_INPUT <= covered, 'add a bad-input case for the new command'


@pytest.mark.parametrize('argv', BAD_INPUT, ids=' '.join)
def test_bad_input_is_one_line_and_exit_2(results, argv):
    result = results[tuple(argv)]
    err = result['stderr']
    assert 'Traceback' not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert result['returncode'] == 2, (result['returncode'], err)
    assert len(lines) == 1, err
