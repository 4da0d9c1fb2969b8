"""
``sensor_msgs/Image`` and ``CameraInfo`` read from their CDR bytes, the pixels without a copy.

rclpy turns a taken Image into a Python message: a C struct, then an ``array.array`` of its
pixels, two copies of 307,200 bytes for a 640x480 mono8 view and ~0.4 ms of CPU; the
ingestion takes four an instant on a headset's budget (issue 13). Taken raw
(``raw=True``), the bytes are read here with ``simxr_ros.core.cdr``: the pixels are a
read-only numpy view of the message bytes. Of a CameraInfo only the header and the size are
read: that is what the ingestion checks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from simxr_ros.core.cdr import CdrReader, READ_ERRORS
from simxr_ros.errors import CdrError

from ..errors import Rejected


@dataclass(frozen=True)
class ImageWire:
    """The fields of one sensor_msgs/Image; ``data`` is a read-only uint8 view of its bytes."""

    stamp_ns: int
    frame_id: str
    height: int
    width: int
    encoding: str
    is_bigendian: bool
    step: int
    data: np.ndarray


@dataclass(frozen=True)
class CameraInfoSize:
    """The header and the image size (pixels) of one sensor_msgs/CameraInfo."""

    stamp_ns: int
    frame_id: str
    height: int
    width: int


def decode_image(data: bytes) -> ImageWire:
    """Return the fields of an Image from its CDR bytes; ``Rejected('data')`` if malformed."""
    try:
        r = CdrReader(data)
        return ImageWire(stamp_ns=r.stamp_ns(), frame_id=r.string(), height=r.scalar('I'),
                         width=r.scalar('I'), encoding=r.string(),
                         is_bigendian=bool(r.scalar('B')), step=r.scalar('I'),
                         data=r.uint8s())
    except (CdrError, *READ_ERRORS) as exc:
        raise Rejected('data', f'an Image message is cut short or malformed ({exc}); is its '
                               'publisher a ROS 2 camera driver?') from None


def decode_camera_info_size(data: bytes) -> CameraInfoSize:
    """Return the header and size of a CameraInfo from its CDR bytes (``Rejected('data')``)."""
    try:
        r = CdrReader(data)
        return CameraInfoSize(stamp_ns=r.stamp_ns(), frame_id=r.string(),
                              height=r.scalar('I'), width=r.scalar('I'))
    except (CdrError, *READ_ERRORS) as exc:
        raise Rejected('data', f'a CameraInfo message is cut short or malformed ({exc})') \
            from None
