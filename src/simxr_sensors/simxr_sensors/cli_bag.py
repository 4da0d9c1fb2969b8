"""
`simxr bag play|record|info|repair`: argparse wiring for the bag tools.

`register(subparsers)` adds the `bag` command; every leaf parser sets `run`, a callable
taking the parsed namespace and returning the exit status (`sys.exit(args.run(args))`).
Flag names and defaults follow `ros2 bag play` / `ros2 bag record` (Jazzy).
"""

import argparse
import sys
from typing import Any, List

from simxr_sensors.core.bag import BagSource, format_info, repair_bag
from simxr_sensors.core.bag.config import DEFAULT_CLOCK_HZ
from simxr_sensors.core.bag.info import format_integrity
from simxr_sensors.core.bag.integrity import problems, scan_storage_files
from simxr_sensors.errors import BagError

#: Exit status of a user error (a bad path, a damaged bag): one line on stderr, no traceback.
USER_ERROR = 2


def _add_play(sub: Any) -> None:
    play = sub.add_parser('play', help='play a bag (like ros2 bag play)')
    play.add_argument('bag_path', help='bag directory or .mcap/.db3 file')
    play.add_argument('-s', '--storage', choices=['mcap', 'sqlite3'],
                      help='storage id (detected from the bag; accepted for compatibility)')
    play.add_argument('-r', '--rate', type=float, default=1.0, help='rate factor')
    play.add_argument('--start-offset', type=float, default=0.0,
                      help='seconds of bag time to skip')
    play.add_argument('-l', '--loop', action='store_true', help='start over at the end')
    play.add_argument('--topics', nargs='+', default=[], help='topics to play')
    play.add_argument('-e', '--regex', default='', help='play topics matching this regex')
    play.add_argument('-x', '--exclude-regex', default='',
                      help='do not play topics matching this regex')
    play.add_argument('--exclude-topics', nargs='+', default=[], help='topics not to play')
    play.add_argument('-m', '--remap', nargs='+', default=[],
                      help='topic remapping rules old:=new')
    play.add_argument('--clock', type=float, nargs='?', const=DEFAULT_CLOCK_HZ, default=0.0,
                      help=f'publish /clock at this frequency (Hz; {DEFAULT_CLOCK_HZ:g} '
                      'without a value)')
    play.add_argument('--playback-duration', type=float, default=-1.0,
                      help='seconds of bag time to play; negative: all')
    play.add_argument('--playback-until-sec', type=float, default=-1.0,
                      help='stop at this bag time (s since the epoch); negative: no limit')
    play.add_argument('--start-paused', action='store_true', help='start paused')
    play.add_argument('--read-ahead-queue-size', type=int, default=1000,
                      help='messages read ahead of playback')
    play.add_argument('-d', '--delay', type=float, default=0.0,
                      help='wall seconds to wait before playing')
    play.add_argument('--lockstep', action='store_true',
                      help='publish when the consumer acks instead of on recorded timing')
    play.add_argument('--lockstep-ack-topic', default='~/ack',
                      help='topic whose messages each grant one lockstep credit')
    play.add_argument('--lockstep-ack-type', default='std_msgs/msg/Empty',
                      help='message type of the ack topic')
    play.add_argument('--lockstep-pace-topic', default='',
                      help='one credit releases messages up to the next one on this topic')
    play.add_argument('--lockstep-wait-regex', default='',
                      help='hold messages until the matching topics have matched subscribers')
    play.add_argument('--lockstep-wait-subscribers', nargs='+', default=[], metavar='TOPIC=N',
                      help='hold messages until each TOPIC has N matched subscribers')
    play.set_defaults(run=_play)


def player_parameters(args: argparse.Namespace) -> List[Any]:
    """Return the bag_player node parameters (rclpy Parameter) for parsed play arguments."""
    from rclpy.parameter import Parameter
    values = {
        'uri': args.bag_path, 'rate': args.rate, 'start_offset': args.start_offset,
        'loop': args.loop, 'topics': list(args.topics), 'regex': args.regex,
        'exclude_regex': args.exclude_regex, 'exclude_topics': list(args.exclude_topics),
        'remap': list(args.remap), 'clock': float(args.clock),
        'playback_duration': args.playback_duration,
        'playback_until_sec': args.playback_until_sec, 'start_paused': args.start_paused,
        'read_ahead_queue_size': args.read_ahead_queue_size, 'delay': args.delay,
        'lockstep': args.lockstep, 'lockstep_ack_topic': args.lockstep_ack_topic,
        'lockstep_ack_type': args.lockstep_ack_type,
        'lockstep_wait_regex': args.lockstep_wait_regex,
        'lockstep_wait_subscribers': list(args.lockstep_wait_subscribers),
        'lockstep_pace_topic': args.lockstep_pace_topic,
    }
    return [Parameter(name, Parameter.Type.STRING_ARRAY, value) if isinstance(value, list)
            else Parameter(name, value=value) for name, value in values.items()
            if not (isinstance(value, list) and not value)]


def _play(args: argparse.Namespace) -> int:
    from simxr_sensors.nodes import bag_player
    return bag_player.run(player_parameters(args), args=[sys.argv[0]])


def _add_record(sub: Any) -> None:
    record = sub.add_parser('record', help='record topics to an MCAP bag (like ros2 bag record)')
    record.add_argument('topic_args', nargs='*', metavar='topics', help='topics to record')
    record.add_argument('--topics', nargs='+', default=[], help='topics to record')
    record.add_argument('-a', '--all', action='store_true', help='record every topic')
    record.add_argument('-e', '--regex', default='', help='record topics matching this regex')
    record.add_argument('-x', '--exclude-regex', default='',
                        help='do not record topics matching this regex')
    record.add_argument('--include-hidden-topics', action='store_true',
                        help='also record hidden topics')
    record.add_argument('-o', '--output', default='',
                        help='bag directory to create (default rosbag2_<date>-<time>)')
    record.add_argument('-s', '--storage', choices=['mcap'], default='mcap',
                        help='storage id (only mcap is written)')
    record.add_argument('-p', '--polling-interval', type=int, default=100,
                        help='ms between scans of the graph for new topics')
    record.add_argument('--flush-interval', type=float, default=1.0,
                        help='s between chunk writes (what a SIGKILL can lose)')
    record.set_defaults(run=_record)


def recorder_parameters(args: argparse.Namespace) -> List[Any]:
    """Return the bag_recorder node parameters for parsed record arguments."""
    from rclpy.parameter import Parameter
    params = [Parameter('all', value=args.all), Parameter('regex', value=args.regex),
              Parameter('exclude_regex', value=args.exclude_regex),
              Parameter('include_hidden_topics', value=args.include_hidden_topics),
              Parameter('output', value=args.output),
              Parameter('polling_interval', value=args.polling_interval),
              Parameter('flush_interval', value=args.flush_interval)]
    topics = list(args.topic_args) + list(args.topics)
    if topics:
        params.append(Parameter('topics', Parameter.Type.STRING_ARRAY, topics))
    return params


def _record(args: argparse.Namespace) -> int:
    from simxr_sensors.nodes import bag_recorder
    return bag_recorder.run(recorder_parameters(args), args=[sys.argv[0]])


def _info(args: argparse.Namespace) -> int:
    try:
        with BagSource(args.bag_path) as source:
            text = format_info(source)
            scans = scan_storage_files(source.files)
    except BagError as exc:
        print(f'simxr bag info: {exc}', file=sys.stderr)
        return USER_ERROR
    except OSError as exc:
        print(f'simxr bag info: cannot read {args.bag_path}: {exc.strerror}', file=sys.stderr)
        return USER_ERROR
    print(text + format_integrity(scans), end='')
    damaged = [(f, s) for f, s in scans if not s.intact]
    if damaged:
        print(f'simxr bag info: bag {args.bag_path} is damaged ('
              + '; '.join(f'{f.name}: {len(problems(s))} problem(s)' for f, s in damaged)
              + f', listed under Integrity); run `simxr bag repair {args.bag_path}` to keep '
              'every intact chunk', file=sys.stderr)
        return USER_ERROR
    return 0


def _repair(args: argparse.Namespace) -> int:
    try:
        report = repair_bag(args.bag_path, force=args.force)
    except BagError as exc:
        print(f'simxr bag repair: {exc}', file=sys.stderr)
        return USER_ERROR
    state = 'cut short' if report.truncated else (
        'damaged' if report.skipped else 'intact, rewritten')
    print(f'repaired {report.mcap} ({state}): {report.messages} messages recovered')
    for topic, count in sorted(report.topics.items()):
        print(f'  {topic}: {count}')
    if report.skipped:
        print('what could not be recovered (byte offsets in the original file):')
        for line in report.skipped:
            print(f'  {line}')
    for backup in report.backups:
        print(f'kept the file it replaced as {backup}')
    if report.metadata is None:
        print(f'left {report.bag / "metadata.yaml"} alone: it belongs to another bag; play '
              f'the repaired file as {report.mcap}')
    return 0


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add `bag` with play, record, info and repair to an argparse subparsers object."""
    bag = subparsers.add_parser('bag', help='play, record, inspect and repair rosbag2 bags')
    sub = bag.add_subparsers(dest='bag_command', metavar='{play,record,info,repair}')
    sub.required = True
    _add_play(sub)
    _add_record(sub)
    info = sub.add_parser('info', help='print what ros2 bag info prints, then check every '
                          'chunk CRC (exit 2 if the bag is damaged)')
    info.add_argument('bag_path', help='bag directory or .mcap/.db3 file')
    info.set_defaults(run=_info)
    repair = sub.add_parser(
        'repair', help='rebuild a damaged or cut-short bag into a valid one (every intact '
        'chunk kept; the files it replaces are kept as <name>.orig, .orig.2, ...)')
    repair.add_argument('bag_path', help='bag directory or its .mcap file')
    repair.add_argument('--force', action='store_true',
                        help='rewrite even a bag that reads fine')
    repair.set_defaults(run=_repair)
    return bag
