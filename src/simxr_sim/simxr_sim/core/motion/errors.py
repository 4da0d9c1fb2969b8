"""Exceptions of the motion library (all are ``ValueError`` subclasses)."""

from __future__ import annotations


class MotionError(ValueError):
    """Base class: a motion, a motion file or a motion parameter is not usable."""


class MotionFormatError(MotionError):
    """A project motion file (``.npz``) is missing keys, has wrong shapes or a bad version."""


class BvhError(MotionError):
    """A BVH file is malformed or truncated; the message names the line and what was expected."""


class AmassError(MotionError):
    """An AMASS/SMPL ``.npz`` file is missing keys or has arrays of the wrong shape."""


class RetargetError(MotionError):
    """A source skeleton cannot be mapped onto the SMPL humanoid (e.g. missing joints)."""
