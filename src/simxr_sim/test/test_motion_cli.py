"""``simxr motion`` import / inspect / preview."""

import numpy as np
from simxr_sim import cli_motion
from simxr_sim.core import motion as mo


def test_import_inspect_preview(tmp_path, capsys):
    out = tmp_path / 'walk.npz'
    assert cli_motion.main(['motion', 'import', 'walk', '--format', 'procedural', '-o',
                            str(out), '--duration', '1.0', '--seed', '2']) == 0
    m = mo.load(out)
    assert m.num_frames == 31
    bvh = mo.write_bvh(mo.motion_to_bvh(m, up='y', units='cm'), tmp_path / 'walk.bvh')
    out2 = tmp_path / 'walk_bvh.npz'
    assert cli_motion.main(['motion', 'import', str(bvh), '-o', str(out2), '--fps', '60',
                            '--foot-skate']) == 0
    m2 = mo.load(out2)
    assert m2.fps == 60.0 and m2.num_frames == 61
    capsys.readouterr()
    assert cli_motion.main(['motion', 'inspect', str(out2)]) == 0
    text = capsys.readouterr().out
    assert 'frames: 61' in text and 'foot L: contact' in text and 'skating' in text
    video = tmp_path / 'walk.avi'
    assert cli_motion.main(['motion', 'preview', str(out), '-o', str(video), '--size', '96',
                            '--max-frames', '5']) == 0
    assert video.stat().st_size > 0
    frames = list(cli_motion.render_stick_frames(m, 64, 2))
    assert len(frames) == 2 and frames[0].shape == (64, 128, 3)
    assert np.any(frames[0] < 255)


def test_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / 'bad.bvh'
    bad.write_text('HIERARCHY\nROOT x\n')
    assert cli_motion.main(['motion', 'inspect', str(bad)]) == 2
    assert 'error:' in capsys.readouterr().err
