"""The demo's headset bag cache: rendered once per clip content, again when the clip changes."""

from simxr_bringup import cli_demo
from simxr_data.core import dataset


def test_a_changed_clip_is_rendered_again(tmp_path, monkeypatch):
    rendered = []

    def fake_generate(motions, folder, config):   # stands in for the renderer (seconds a clip)
        rendered.append(motions[0])
        (folder / 'bags' / 'clip').mkdir(parents=True)
    monkeypatch.setattr(dataset, 'generate', fake_generate)
    clip = tmp_path / 'clip.npz'
    clip.write_bytes(b'first import')
    first = cli_demo.render_bag(clip, 'quest2', tmp_path / 'cache')
    assert cli_demo.render_bag(clip, 'quest2', tmp_path / 'cache') == first
    assert len(rendered) == 1                       # the second call used the cache
    clip.write_bytes(b're-imported')
    second = cli_demo.render_bag(clip, 'quest2', tmp_path / 'cache')
    assert len(rendered) == 2 and second != first and first.is_dir()
