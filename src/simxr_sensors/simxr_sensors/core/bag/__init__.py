"""Bag playback, recording, inspection and repair (rosbags + mcap; no rclpy here)."""

from simxr_sensors.core.bag.config import (CUMULATIVE_ACK_TYPES, parse_remaps,
                                           parse_wait_subscribers, PlayerConfig, RecorderConfig)
from simxr_sensors.core.bag.engine import PlaybackEngine
from simxr_sensors.core.bag.info import format_info
from simxr_sensors.core.bag.qos import adapt_offer, adapt_request, QosSpec
from simxr_sensors.core.bag.repair import count_messages, repair_bag, RepairReport
from simxr_sensors.core.bag.source import BagSource, TopicMeta
from simxr_sensors.core.bag.writer import BagWriter

__all__ = [
    'adapt_offer', 'adapt_request', 'BagSource', 'BagWriter', 'count_messages',
    'CUMULATIVE_ACK_TYPES', 'format_info',
    'parse_remaps', 'parse_wait_subscribers', 'PlaybackEngine', 'PlayerConfig', 'QosSpec',
    'RecorderConfig',
    'repair_bag', 'RepairReport', 'TopicMeta',
]
