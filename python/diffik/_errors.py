"""Exception classes of diffik. Every error raised by diffik is a DiffikError."""

from __future__ import annotations


class DiffikError(Exception):
    """Base class of every error diffik raises."""


class UrdfError(DiffikError, ValueError):
    """The URDF could not be read, or describes something unsupported on the chain."""


class UnknownNameError(DiffikError, LookupError):
    """A link, frame, joint, robot or option name that does not exist.

    ``name`` is the name asked for and ``available`` lists the valid names.
    """

    name: str
    available: list[str]


class ShapeError(DiffikError, ValueError):
    """An array of the wrong size or shape ("expected 7 joint values, got 6")."""


class NonFiniteError(DiffikError, ValueError):
    """NaN or infinity in an input."""


class InvalidParameterError(DiffikError, ValueError):
    """A parameter outside its valid range, or otherwise unusable."""


class SingularError(DiffikError, ArithmeticError):
    """A quantity undefined at this configuration, e.g. an analytical Jacobian at gimbal lock."""


# Shown as diffik.ShapeError (the public name) in tracebacks and reprs, not as this private module.
for _cls in (
    DiffikError,
    UrdfError,
    UnknownNameError,
    ShapeError,
    NonFiniteError,
    InvalidParameterError,
    SingularError,
):
    _cls.__module__ = "diffik"
del _cls

__all__ = [
    "DiffikError",
    "InvalidParameterError",
    "NonFiniteError",
    "ShapeError",
    "SingularError",
    "UnknownNameError",
    "UrdfError",
]
