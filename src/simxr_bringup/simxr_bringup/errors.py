"""Errors of the bring-up package (graph files, launching)."""


class BringupError(Exception):
    """Base class of every error this package raises."""


class GraphFileError(BringupError):
    """A graph (launch) description is missing, malformed or names something unknown."""


class PackageNotFoundError(BringupError):
    """A package or executable named by a graph is not installed in any prefix."""
