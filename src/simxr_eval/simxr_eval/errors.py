"""Errors of the simxr_eval package; each message says what failed and how to fix it."""


class EvalError(Exception):
    """Base class of every error raised on purpose by simxr_eval."""


class MetricInputError(EvalError, ValueError):
    """Arrays given to a metric have the wrong shape, too few frames or NaN."""
