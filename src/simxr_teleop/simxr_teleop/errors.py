"""Exceptions of simxr_teleop: each message says what failed and how to fix it."""


class TeleopError(Exception):
    """Base class of the package's errors."""


class RobotDescriptionError(TeleopError):
    """A robot description file is missing, malformed or inconsistent."""


class RetargetError(TeleopError):
    """The avatar state cannot be retargeted (wrong body count, NaN, ...)."""
