"""Errors raised while reading motion files."""

from __future__ import annotations

from motionprior.errors import InputFileError

__all__ = ["MotionFileError"]


class MotionFileError(InputFileError):
    """A motion file (or motion manifest) is unreadable, unsafe or malformed."""
