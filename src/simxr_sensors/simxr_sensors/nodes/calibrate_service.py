"""
``~/calibrate`` of the headset ingestion, served from a helper node on a thread of its own.

The call waits (seconds) for the wearer to stand still while the ingestion's executor runs
the pose callbacks that end it; blocking a thread of its own, it needs no coroutine, which
Jazzy's EventsExecutor (``simxr_ros.runtime``) cannot run. The calibration itself (the
still-period detector, applying and saving it) is the ingestion node's and its core's.
"""

from __future__ import annotations

from concurrent.futures import Future
import threading
from typing import Any, Optional

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from simxr_msgs.srv import Calibrate
from simxr_sensors.core.calibration_session import CalibrationOutcome
from simxr_sensors.errors import SensorsError


class CalibrateService:
    """simxr_msgs/srv/Calibrate at ``<node>/calibrate`` for a ``HeadsetIngestNode``."""

    def __init__(self, node: Any) -> None:
        """Create the helper node and its service, and start spinning it."""
        self._node = node
        self._helper = Node(f'_{node.get_name()}_calibrate', context=node.context,
                            namespace=node.get_namespace(), start_parameter_services=False,
                            enable_rosout=False)
        self._helper.create_service(Calibrate, f'{node.get_fully_qualified_name()}/calibrate',
                                    self.handle)
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self._helper)
        self._thread = threading.Thread(target=self._executor.spin, name='calibrate service',
                                        daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the thread and destroy the helper node."""
        self._executor.shutdown(timeout_sec=1.0)
        self._thread.join(timeout=2.0)
        self._helper.destroy_node()

    def handle(self, request: Any, response: Any) -> Any:
        """Wait for a still period, apply and save the calibration (simxr_msgs/Calibrate)."""
        future: Future = Future()
        try:
            with self._node.guard.lock:
                self._node.start_calibration(request.timeout, request.user, request.session,
                                             request.save, future)
        except SensorsError as exc:
            response.success, response.message = False, str(exc)
            return response
        outcome = self._wait(future)
        if outcome is None:
            response.success, response.message = False, 'the node is shutting down'
            return response
        response.success, response.message = outcome.ok, outcome.message
        response.path = outcome.path
        if outcome.result is not None:
            response.floor_offset = outcome.result.floor_offset_m
            response.height_scale = outcome.result.height_scale
            response.head_height = outcome.result.wearer_head_height_m
        return response

    def _wait(self, future: Future) -> Optional[CalibrationOutcome]:
        """Wait for the outcome; None if the node's context shuts down first."""
        while self._node.context.ok():
            try:
                return future.result(timeout=0.1)
            except TimeoutError:
                continue
        return None
