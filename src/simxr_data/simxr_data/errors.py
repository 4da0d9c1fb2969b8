"""Exceptions of simxr_data: each message says what failed and how to fix it."""


class DataError(Exception):
    """Base class of every error this package raises on purpose."""


class RenderConfigError(DataError, ValueError):
    """A renderer or randomization setting is out of range."""


class DatasetError(DataError):
    """A dataset could not be generated, resumed, inspected or verified."""


class MotionInputError(DatasetError, ValueError):
    """A source motion cannot be loaded or holds invalid values (NaNs, no frames)."""
