"""Exceptions of simxr_ros; each message says what failed and how to fix it."""


class RosLayerError(Exception):
    """Base class of every error simxr_ros raises on purpose."""


class ParameterTypeError(RosLayerError, TypeError):
    """A parameter was given a value of the wrong type (``-p name:=value``, a params file)."""


class CdrError(RosLayerError, ValueError):
    """Bytes taken from a topic are not the plain CDR the reader expects."""
