"""Errors raised while reading motion files."""

from __future__ import annotations

from pathlib import Path

__all__ = ["MotionFileError"]


class MotionFileError(ValueError):
    """A motion file is unreadable, unsafe or malformed.

    ``str(err)`` is the one-line ``"PATH: problem"``; ``path`` and ``problem`` keep the parts so
    callers can reformat them.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{path}: {problem}")

    def __reduce__(self) -> tuple[type[MotionFileError], tuple[Path, str]]:
        # The default reduce passes the formatted message as the only argument, which would
        # break pickling across processes (e.g. multiprocessing workers loading clips).
        return (type(self), (self.path, self.problem))
