"""
Bag player node: republishes a rosbag2 bag like `ros2 bag play` (engine in core/bag).

Topics: every played topic (remapped) with its recorded QoS, as raw CDR; `/clock`
(rosgraph_msgs/Clock, best effort, depth 1) at `clock` Hz when > 0; `~/loop`
(std_msgs/Header) on each time jump: stamp = the new bag time, frame_id = 'loop' when the bag
starts over (/clock then goes backwards) or 'seek' after a seek. Consumers reset on it.

Services (std_srvs/Trigger): `~/pause`, `~/resume`, `~/toggle_paused`, `~/is_paused`
(message 'paused' or 'playing'), `~/play_next` (one message while paused). With simxr_msgs:
`~/set_paused` (SetPaused; std_srvs/SetBool without it), `~/set_rate` (SetRate), `~/seek`
(Seek). The `rate` parameter can also be set at runtime.

Lockstep (`lockstep: true`): timing is ignored; each message on `lockstep_ack_topic` (any
type, `lockstep_ack_type`) or each `~/play_next` call grants one credit; a credit releases one
message, or with `lockstep_pace_topic` every message up to and including the next one on that
topic (one credit per frame). The consumer acks once when it is ready, then once per frame.
An integer ack type (std_msgs/UInt64, ...) is cumulative: `data` is the number of credits in
all since the start, so the consumer can repeat it until the frame comes (an ack sent before
the player's subscription matched is not lost, and a repeat never releases a frame twice).
With `lockstep_wait_regex`, nothing leaves before every played topic it matches has a matched
subscriber, and `lockstep_wait_subscribers` (`TOPIC=N`) raises that to N for a topic several
nodes read: a frame published before its reader matched would be lost to it, and the
lockstep would wait for it forever (or an evaluation would miss its first frames).
"""

import importlib
import sys
import threading
import time
from typing import Any, Dict, List, Optional, Sequence

from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from simxr_ros.params import declare_value
from simxr_ros.runtime import exit_process, run_node, USAGE_STATUS
from simxr_ros.stamps import stamp_msg, stamp_ns
from simxr_sensors.core.bag import (adapt_offer, BagSource, CUMULATIVE_ACK_TYPES, parse_remaps,
                                    parse_wait_subscribers, PlaybackEngine, PlayerConfig)
from simxr_sensors.errors import BagConfigError, BagError, MessageTypeError
from simxr_sensors.nodes.bag_ros import import_message_class, qos_to_rclpy
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger

#: Lockstep: seconds of holding for unmatched topics before a warning says which.
_MATCH_WARN_S = 5.0

# name: (default, description); STRING_ARRAY parameters have no default value.
PLAYER_PARAMETERS: Dict[str, Any] = {
    'uri': ('', 'bag directory or .mcap/.db3 file'),
    'rate': (1.0, 'rate factor on recorded timing (settable at runtime)'),
    'start_offset': (0.0, 's of bag time skipped at the start'),
    'playback_duration': (-1.0, 's of bag time played from the start point; < 0: all'),
    'playback_until_sec': (-1.0, 'stop at this bag time (s since epoch); < 0: no limit'),
    'loop': (False, 'start over at the end'),
    'topics': (Parameter.Type.STRING_ARRAY, 'topics to play; empty: all'),
    'regex': ('', 'play only topics matching this regex'),
    'exclude_regex': ('', 'do not play topics matching this regex'),
    'exclude_topics': (Parameter.Type.STRING_ARRAY, 'topics not to play'),
    'remap': (Parameter.Type.STRING_ARRAY, 'old_topic:=new_topic rules'),
    'clock': (0.0, '/clock frequency in Hz; 0: no /clock'),
    'start_paused': (False, 'start paused'),
    'read_ahead_queue_size': (1000, 'messages read ahead'),
    'delay': (0.0, 'wall s to wait before playing'),
    'lockstep': (False, 'publish on consumer credits instead of recorded timing'),
    'lockstep_ack_topic': ('~/ack', 'topic whose messages grant lockstep credits'),
    'lockstep_ack_type': ('std_msgs/msg/Empty',
                          'ack message type; an integer type (UInt64) is cumulative'),
    'lockstep_pace_topic': ('', 'recorded topic ending one credit; empty: one per message'),
    'lockstep_wait_regex': ('', 'lockstep: hold messages until the matching topics have '
                            'matched subscribers'),
    'lockstep_wait_subscribers': (Parameter.Type.STRING_ARRAY,
                                  'lockstep: TOPIC=N entries, topics that hold the replay '
                                  'until N subscribers matched'),
    'wait_for_acked_timeout': (1.0, 'wall s to wait at the end for reliable subscribers'),
}


def _optional_srv(name: str) -> Optional[Any]:
    try:
        return getattr(importlib.import_module('simxr_msgs.srv'), name)
    except (ImportError, AttributeError):
        return None


class BagPlayerNode(Node):
    """Plays one bag; playback starts in a thread as soon as the node is built."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, open the bag, create publishers/services, start playing."""
        super().__init__(kwargs.pop('node_name', 'bag_player'), **kwargs)
        self.error: Optional[BaseException] = None
        self._source: Optional[BagSource] = None
        try:
            self.config = self._read_config()
            self._source = BagSource(self.config.uri)
            self._setup()
        except BaseException:
            if self._source is not None:
                self._source.close()
            Node.destroy_node(self)
            raise
        self._thread = threading.Thread(target=self._run, name='bag-player', daemon=True)
        self._thread.start()

    # ---- set-up --------------------------------------------------------------------------
    def _read_config(self) -> PlayerConfig:
        values = {}
        for name, (default, description) in PLAYER_PARAMETERS.items():
            values[name] = declare_value(self, name, default, description=description)
        return PlayerConfig(
            uri=values['uri'], rate=float(values['rate']),
            start_offset=float(values['start_offset']),
            playback_duration=float(values['playback_duration']),
            playback_until_sec=float(values['playback_until_sec']), loop=values['loop'],
            topics=tuple(values['topics'] or ()), regex=values['regex'],
            exclude_regex=values['exclude_regex'],
            exclude_topics=tuple(values['exclude_topics'] or ()),
            remap=parse_remaps(values['remap'] or ()), clock_hz=float(values['clock']),
            start_paused=values['start_paused'],
            read_ahead_queue_size=int(values['read_ahead_queue_size']),
            delay=float(values['delay']), lockstep=values['lockstep'],
            lockstep_ack_topic=values['lockstep_ack_topic'],
            lockstep_ack_type=values['lockstep_ack_type'],
            lockstep_pace_topic=values['lockstep_pace_topic'],
            lockstep_wait_regex=values['lockstep_wait_regex'],
            lockstep_wait_subscribers=parse_wait_subscribers(
                values['lockstep_wait_subscribers'] or ()),
            wait_for_acked_timeout=float(values['wait_for_acked_timeout']))

    def _setup(self) -> None:
        cfg = self.config
        chosen, missing = self._source.select(cfg.topics, cfg.regex, cfg.exclude_regex,
                                              cfg.exclude_topics)
        for topic in missing:
            self.get_logger().warning(f'topic {topic} is not in the bag; ignoring it')
        remap = dict(cfg.remap)
        meta = self._source.topics
        self._pubs: Dict[str, Any] = {}
        for topic in chosen:
            try:
                msg_class = import_message_class(meta[topic].msgtype)
            except MessageTypeError as exc:
                self.get_logger().warning(f'ignoring topic {topic}: {exc}')
                continue
            qos = qos_to_rclpy(adapt_offer(meta[topic].qos))
            self._pubs[topic] = self.create_publisher(msg_class, remap.get(topic, topic), qos)
        if not self._pubs:
            raise MessageTypeError(f'no topic of {cfg.uri} can be played: none of the message '
                                   'types of the selected topics is importable')
        self.topics: List[str] = [t for t in chosen if t in self._pubs]
        self.engine = PlaybackEngine(self._source, self.topics, cfg, self._publish,
                                     self._on_jump)
        self._loop_pub = self.create_publisher(Header, '~/loop', 10)
        self._clock_pub = None
        if cfg.clock_hz > 0.0:
            self._clock_pub = self.create_publisher(
                Clock, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
            self.create_timer(1.0 / cfg.clock_hz, self._publish_clock)
        if cfg.lockstep:
            self._subscribe_acks(cfg)
            self._hold_until_matched(cfg.subscribers_needed(self.topics))
        self._create_services()
        self.add_on_set_parameters_callback(self._on_parameters)
        self.done = self.engine.finished

    def _hold_until_matched(self, needed: Dict[str, int]) -> None:
        """Lockstep: hold messages until each topic of ``needed`` has that many subscribers."""
        if not needed:
            return
        self.engine.hold(True)
        started = time.monotonic()

        def check() -> None:
            unmatched = [f'{t} ({self._pubs[t].get_subscription_count()} of {n})'
                         for t, n in needed.items() if self._pubs[t].get_subscription_count() < n]
            if not unmatched:
                self.engine.hold(False)
                timer.cancel()
            elif time.monotonic() - started > _MATCH_WARN_S:
                self.get_logger().warning(
                    f'lockstep: holding the replay until {", ".join(unmatched)} have '
                    'their subscribers (lockstep_wait_regex, lockstep_wait_subscribers)',
                    throttle_duration_sec=5.0)
        timer = self.create_timer(0.05, check)

    def _subscribe_acks(self, cfg: PlayerConfig) -> None:
        ack_type = import_message_class(cfg.lockstep_ack_type)
        if cfg.lockstep_ack_type in CUMULATIVE_ACK_TYPES:
            self.create_subscription(ack_type, cfg.lockstep_ack_topic,
                                     lambda msg: self.engine.ack_until(int(msg.data)), 10)
        else:
            self.create_subscription(ack_type, cfg.lockstep_ack_topic,
                                     lambda _: self.engine.ack(), 10, raw=True)

    def _create_services(self) -> None:
        for name, handler in (('pause', self.handle_pause), ('resume', self.handle_resume),
                              ('toggle_paused', self.handle_toggle_paused),
                              ('is_paused', self.handle_is_paused),
                              ('play_next', self.handle_play_next)):
            self.create_service(Trigger, f'~/{name}', handler)
        #: simxr_msgs/srv/SetPaused, or std_srvs/SetBool where simxr_msgs is missing.
        self.set_paused_type = _optional_srv('SetPaused') or SetBool
        self.create_service(self.set_paused_type, '~/set_paused', self.handle_set_paused)
        for name, type_name, handler in (('set_rate', 'SetRate', self.handle_set_rate),
                                         ('seek', 'Seek', self.handle_seek)):
            srv = _optional_srv(type_name)
            if srv is None:
                self.get_logger().warning(
                    f'simxr_msgs/srv/{type_name} is not importable: no ~/{name} service '
                    '(source the workspace that builds simxr_msgs)')
            else:
                self.create_service(srv, f'~/{name}', handler)

    # ---- playback thread callbacks -------------------------------------------------------
    def _run(self) -> None:
        try:
            self.engine.run()
        except BagError as exc:
            self.error = exc
            self.get_logger().error(str(exc))

    def _publish(self, topic: str, data: bytes, stamp: int) -> None:
        self._pubs[topic].publish(data)

    def _publish_clock(self) -> None:
        if self._clock_pub is not None:
            self._clock_pub.publish(Clock(clock=stamp_msg(self.engine.clock_ns())))

    def _on_jump(self, stamp: int, why: str) -> None:
        self._loop_pub.publish(Header(stamp=stamp_msg(stamp), frame_id=why))
        self._publish_clock()

    # ---- services ------------------------------------------------------------------------
    def handle_pause(self, request: Any, response: Any) -> Any:
        """Pause playback."""
        self.engine.pause()
        response.success, response.message = True, 'paused'
        return response

    def handle_resume(self, request: Any, response: Any) -> Any:
        """Resume playback."""
        self.engine.resume()
        response.success, response.message = True, 'playing'
        return response

    def handle_toggle_paused(self, request: Any, response: Any) -> Any:
        """Pause if playing, resume if paused."""
        if self.engine.paused:
            return self.handle_resume(request, response)
        return self.handle_pause(request, response)

    def handle_is_paused(self, request: Any, response: Any) -> Any:
        """Report 'paused' or 'playing' in the message."""
        response.success = True
        response.message = 'paused' if self.engine.paused else 'playing'
        return response

    def handle_play_next(self, request: Any, response: Any) -> Any:
        """Publish one message while paused (or grant a credit in lockstep)."""
        response.success = self.engine.play_next()
        response.message = 'published one message' if response.success else (
            'play_next works only while paused (or in lockstep) and before the end')
        return response

    def handle_set_paused(self, request: Any, response: Any) -> Any:
        """Pause (true) or resume (false); SetPaused.paused or SetBool.data."""
        paused = getattr(request, 'paused', getattr(request, 'data', False))
        return self.handle_pause(request, response) if paused else self.handle_resume(
            request, response)

    def handle_set_rate(self, request: Any, response: Any) -> Any:
        """Set the rate factor (> 0)."""
        try:
            self.engine.set_rate(float(request.rate))
        except BagConfigError as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success, response.message = True, f'rate {request.rate}'
        return response

    def handle_seek(self, request: Any, response: Any) -> Any:
        """Jump to a bag time (builtin_interfaces/Time)."""
        response.success = self.engine.seek(stamp_ns(request.time))
        response.message = 'seeked' if response.success else 'playback has ended'
        return response

    def _on_parameters(self, params: Sequence[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name == 'rate':
                try:
                    self.engine.set_rate(float(param.value))
                except (BagConfigError, TypeError, ValueError) as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # ---- shutdown ------------------------------------------------------------------------
    def wait_for_acked(self) -> None:
        """Wait until reliable subscribers acknowledged what was published, bounded in all."""
        # One deadline for every topic: a quest2 bag has 12 reliable topics, and when its
        # subscribers are being stopped none acknowledges: a timeout per topic can make the
        # player outlast the launcher's grace periods (a CI run saw it killed so).
        deadline = time.monotonic() + self.config.wait_for_acked_timeout
        for pub in self._pubs.values():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                break
            pub.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))

    def destroy_node(self) -> None:
        """Stop playback, close the bag, destroy the node."""
        engine = getattr(self, 'engine', None)
        if engine is not None:
            engine.stop()
            self._thread.join()
        if self._source is not None:
            self._source.close()
        super().destroy_node()


def _finish(node: BagPlayerNode) -> int:
    if not node.done.is_set():
        return 0  # stopped by SIGINT/SIGTERM: nothing more to deliver
    node.wait_for_acked()
    return 0 if node.error is None else USAGE_STATUS  # a damaged bag: a user error


def run(parameter_overrides: Sequence[Parameter] = (), args: Optional[List[str]] = None) -> int:
    """Play a bag to its end (or until SIGINT/SIGTERM); return the exit status."""
    return run_node(lambda: BagPlayerNode(parameter_overrides=list(parameter_overrides)),
                    'bag_player', args, (BagError,), until=lambda node: node.done.is_set(),
                    finish=_finish)


def main(args: Optional[List[str]] = None) -> None:
    """Console entry point: `bag_player --ros-args -p uri:=<bag> ...`."""
    exit_process(run(args=args if args is not None else sys.argv))


if __name__ == '__main__':
    main()
