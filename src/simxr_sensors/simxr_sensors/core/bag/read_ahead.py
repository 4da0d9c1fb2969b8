"""A reader thread that keeps a bounded queue of upcoming bag messages filled."""

import queue
import threading
from typing import Iterator, Optional, Union

from simxr_sensors.core.bag.source import BagMessage
from simxr_sensors.errors import BagCorruptError, BagError


class EndOfBag:
    """Marker: the message stream is exhausted."""


END = EndOfBag()

#: Wall seconds between checks of the stop flag while the queue is full.
_PUT_POLL_S = 0.05


class ReadAhead:
    """Iterate `messages` in a thread into a queue of at most `size` entries."""

    def __init__(self, messages: Iterator[BagMessage], size: int) -> None:
        """Start the reader thread at once."""
        self._messages = messages
        self._queue: 'queue.Queue[Union[BagMessage, EndOfBag, BagError]]' = queue.Queue(size)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._fill, name='bag-read-ahead', daemon=True)
        self._thread.start()

    def _put(self, item: Union[BagMessage, EndOfBag, BagError]) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=_PUT_POLL_S)
                return True
            except queue.Full:
                continue
        return False

    def _fill(self) -> None:
        try:
            for item in self._messages:
                if not self._put(item):
                    return
            self._put(END)
        except BagError as exc:
            self._put(exc)
        except Exception as exc:  # noqa: B902 - a dead reader thread would stall playback
            self._put(BagCorruptError(f'reading the bag failed ({type(exc).__name__}: {exc}); '
                                      'the storage file is damaged: copy it again, or for a '
                                      'recording cut short run `simxr bag repair`'))
        finally:
            close = getattr(self._messages, 'close', None)
            if close is not None:
                close()

    def get(self, timeout: float) -> Optional[Union[BagMessage, EndOfBag]]:
        """Next message, END, or None if nothing came within `timeout` s; re-raises errors."""
        try:
            item = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if isinstance(item, BagError):
            raise item
        return item

    def close(self) -> None:
        """Stop the reader thread and wait for it (the bag reader is free afterwards)."""
        self._stop.set()
        self._thread.join()
