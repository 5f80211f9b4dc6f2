"""The error every loader raises for bad input: one line, ``"PATH: problem"``.

The CLI turns it into exit status 2 with that line and no traceback. It lives below every
package (motion files, configs, manifests, checkpoints all raise it).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from pathlib import Path

__all__ = ["InputFileError", "closest"]


def closest(key: object, names: Iterable[str]) -> str | None:
    """The known name closest in spelling to a key that is not one (for "did you mean")."""
    close = difflib.get_close_matches(str(key), list(names), n=1, cutoff=0.6)
    return close[0] if close else None


class InputFileError(ValueError):
    """A file is unreadable, unsafe or malformed.

    ``str(err)`` is the one-line ``"PATH: problem"``; ``path`` and ``problem`` keep the parts so
    callers can reformat them.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = " ".join(str(problem).split())  # always one line
        super().__init__(f"{path}: {self.problem}")

    def __reduce__(self) -> tuple[type[InputFileError], tuple[Path, str]]:
        # The default reduce passes the formatted message as the only argument, which would
        # break pickling across processes (e.g. multiprocessing workers loading clips).
        return (type(self), (self.path, self.problem))
