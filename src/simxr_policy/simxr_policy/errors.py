"""Errors of the simxr_policy package; each message says what failed and how to fix it."""


class PolicyError(Exception):
    """Base class of every error raised on purpose by simxr_policy."""


class PolicyInputError(PolicyError, ValueError):
    """A policy got an observation it cannot act on (unknown motion, wrong size, NaN)."""


class PolicyConfigError(PolicyError, ValueError):
    """A training or policy setting is out of range, unknown or malformed."""


class CheckpointError(PolicyError):
    """A checkpoint cannot be read, is corrupt, or does not fit this humanoid or code."""
