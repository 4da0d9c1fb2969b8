"""
Bag recorder node: records topics of any type to an MCAP bag, like `ros2 bag record`.

Topics are found with get_topic_names_and_types every `polling_interval` ms; a topic is
subscribed (raw CDR, QoS adapted to what its publishers offer) once it has a publisher, and
the publishers' QoS profiles go into the metadata. Messages are stamped with the node clock
on receipt. Chunks are flushed every `flush_interval` s; SIGINT/SIGTERM close the bag
(metadata.yaml written); after a SIGKILL run `simxr bag repair <bag>`. Custom types need
their rclpy package importable and their .msg under AMENT_PREFIX_PATH share/<pkg>/msg/.
"""

from functools import partial
from pathlib import Path
import re
import sys
import time
from typing import Any, Dict, List, Optional, Sequence

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from simxr_ros.params import declare_value
from simxr_ros.runtime import exit_process, run_node
from simxr_sensors.core.bag import adapt_request, BagWriter, RecorderConfig
from simxr_sensors.core.bag.msgdefs import ament_prefixes
from simxr_sensors.errors import BagError, MessageTypeError
from simxr_sensors.nodes.bag_ros import import_message_class, qos_from_rclpy, qos_to_rclpy

# name: (default, description)
RECORDER_PARAMETERS: Dict[str, Any] = {
    'output': ('', 'bag directory to create; empty: rosbag2_YYYY_MM_DD-HH_MM_SS'),
    'topics': (Parameter.Type.STRING_ARRAY, 'topics to record'),
    'all': (False, 'record every topic'),
    'regex': ('', 'record topics matching this regex'),
    'exclude_regex': ('', 'do not record topics matching this regex'),
    'include_hidden_topics': (False, 'also record hidden topics'),
    'polling_interval': (100, 'ms between graph scans'),
    'flush_interval': (1.0, 's between chunk flushes'),
    'chunk_size': (2 ** 20, 'bytes of a chunk that trigger a write'),
    'queue_depth': (1000, 'subscription queue depth (keep last)'),
}


def default_output() -> str:
    """Return the bag name ros2 bag record would choose now."""
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


def _hidden(topic: str) -> bool:
    return any(part.startswith('_') for part in topic.split('/'))


class BagRecorderNode(Node):
    """Records the configured topics until `close_bag()`."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, create the bag, start scanning the graph."""
        super().__init__(kwargs.pop('node_name', 'bag_recorder'), **kwargs)
        values = {name: declare_value(self, name, default, description=description)
                  for name, (default, description) in RECORDER_PARAMETERS.items()}
        try:
            self.config = RecorderConfig(
                output=values['output'] or default_output(),
                topics=tuple(values['topics'] or ()), all_topics=values['all'],
                regex=values['regex'], exclude_regex=values['exclude_regex'],
                include_hidden_topics=values['include_hidden_topics'],
                polling_interval_ms=int(values['polling_interval']),
                flush_interval=float(values['flush_interval']),
                chunk_size=int(values['chunk_size']),
                queue_depth=int(values['queue_depth']))
            self.writer = BagWriter(Path(self.config.output), self.config.chunk_size,
                                    prefixes=ament_prefixes())
        except BaseException:
            Node.destroy_node(self)
            raise
        self._subs: Dict[str, Any] = {}
        self._skipped: Dict[str, str] = {}
        self.create_timer(self.config.polling_interval_ms / 1000.0, self.discover)
        self.create_timer(self.config.flush_interval, self.writer.flush)
        self.get_logger().info(f'recording to {self.config.output}')
        self.discover()

    def wanted(self, topic: str) -> bool:
        """Whether the configuration selects `topic`."""
        cfg = self.config
        if cfg.exclude_regex and re.search(cfg.exclude_regex, topic):
            return False
        if topic in cfg.topics:
            return True
        if _hidden(topic) and not cfg.include_hidden_topics:
            return False
        return cfg.all_topics or bool(cfg.regex and re.search(cfg.regex, topic))

    def discover(self) -> None:
        """Subscribe to every wanted topic that has publishers now."""
        try:
            self._discover()
        except _rclpy.RCLError:
            # SIGINT/SIGTERM shut the context down while the graph was being queried: the
            # spin is ending and the bag is closed next; anything else is a real error.
            if self.context.ok():
                raise

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped or not self.wanted(topic):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = types[0]
            try:
                msg_class = import_message_class(msgtype)
                offers = [qos_from_rclpy(i.qos_profile) for i in infos]
                type_hash = str(infos[0].topic_type_hash)
                self.writer.add_topic(topic, msgtype, offers,
                                      type_hash if type_hash.startswith('RIHS01_') else '')
            except MessageTypeError as exc:
                self._skipped[topic] = str(exc)
                self.get_logger().warning(f'not recording {topic}: {exc}')
                continue
            self._subs[topic] = self.create_subscription(
                msg_class, topic, partial(self._on_message, topic),
                qos_to_rclpy(adapt_request(offers, self.config.queue_depth)), raw=True)
            self.get_logger().info(f'recording {topic} ({msgtype})')

    def _on_message(self, topic: str, data: bytes) -> None:
        self.writer.write(topic, self.get_clock().now().nanoseconds, data)

    def close_bag(self) -> None:
        """Close the bag (MCAP summary and metadata.yaml); safe to call twice."""
        self.writer.close()

    def destroy_node(self) -> None:
        """Close the bag (whatever ended the recording), then destroy the node."""
        self.close_bag()
        super().destroy_node()


def _finish(node: BagRecorderNode) -> int:
    node.close_bag()
    counts = node.writer.counts
    print(f'bag_recorder: wrote {sum(counts.values())} messages to {node.config.output}: '
          f'{counts}', file=sys.stderr)
    return 0


def run(parameter_overrides: Sequence[Parameter] = (), args: Optional[List[str]] = None) -> int:
    """
    Record until SIGINT/SIGTERM, then close the bag; return the exit status.

    Bad settings or output (BagError) are a user error: one line, exit status 2.
    """
    return run_node(lambda: BagRecorderNode(parameter_overrides=list(parameter_overrides)),
                    'bag_recorder', args, (BagError,), finish=_finish)


def main(args: Optional[List[str]] = None) -> None:
    """Console entry point: `bag_recorder --ros-args -p topics:=[/a] -p output:=bag`."""
    exit_process(run(args=args if args is not None else sys.argv))


if __name__ == '__main__':
    main()
