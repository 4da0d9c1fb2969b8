"""`simxr bag ...` argument wiring, info and repair through the CLI functions."""

import argparse
import shutil

import pytest
from simxr_sensors import cli_bag


def parser():
    top = argparse.ArgumentParser(prog='simxr')
    cli_bag.register(top.add_subparsers(dest='command'))
    return top


def test_play_flags_match_ros2_bag_play_and_map_to_parameters():
    args = parser().parse_args([
        'bag', 'play', 'some_bag', '-r', '2', '--start-offset', '1.5', '-l',
        '--topics', '/a', '/b', '-m', '/a:=/x', '--clock', '--playback-duration', '3',
        '--start-paused', '--read-ahead-queue-size', '10', '-d', '0.5'])
    params = {p.name: p.value for p in cli_bag.player_parameters(args)}
    assert params['uri'] == 'some_bag' and params['rate'] == 2.0
    assert params['start_offset'] == 1.5 and params['loop'] is True
    assert list(params['topics']) == ['/a', '/b'] and list(params['remap']) == ['/a:=/x']
    assert params['clock'] == 40.0 and params['playback_duration'] == 3.0
    assert params['start_paused'] and params['read_ahead_queue_size'] == 10
    assert params['delay'] == 0.5 and 'exclude_topics' not in params
    defaults = {p.name: p.value for p in cli_bag.player_parameters(
        parser().parse_args(['bag', 'play', 'b']))}
    assert defaults['rate'] == 1.0 and defaults['clock'] == 0.0 and not defaults['loop']
    assert defaults['read_ahead_queue_size'] == 1000 and defaults['playback_duration'] == -1.0
    assert args.run is not None


def test_record_flags_map_to_parameters():
    args = parser().parse_args(['bag', 'record', '/a', '--topics', '/b', '-o', 'out', '-p',
                                '50'])
    params = {p.name: p.value for p in cli_bag.recorder_parameters(args)}
    assert list(params['topics']) == ['/a', '/b'] and params['output'] == 'out'
    assert params['polling_interval'] == 50 and params['all'] is False


def test_info_and_repair_commands(test_bag, tmp_path, capsys):
    path, _ = test_bag
    args = parser().parse_args(['bag', 'info', str(path)])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert 'Messages:          18' in out and 'Topic information: Topic: /a' in out
    args = parser().parse_args(['bag', 'repair', str(path)])
    assert args.run(args) == 1
    assert 'nothing to repair' in capsys.readouterr().err
    broken = tmp_path / 'broken'
    shutil.copytree(path, broken)
    (broken / 'metadata.yaml').unlink()
    (broken / 'bag.mcap').rename(broken / 'broken.mcap')
    args = parser().parse_args(['bag', 'info', str(broken)])
    assert args.run(args) == 1
    assert 'simxr bag repair' in capsys.readouterr().err
    args = parser().parse_args(['bag', 'repair', str(broken), '--no-backup'])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert '18 messages recovered' in out and '/c: 3' in out
    args = parser().parse_args(['bag', 'info', str(broken)])
    assert args.run(args) == 0
    assert 'Messages:          18' in capsys.readouterr().out


def test_bag_needs_a_subcommand():
    with pytest.raises(SystemExit):
        parser().parse_args(['bag'])
