"""Strict JSON for everything the project writes: a non-finite float (a metric of a run
without a task, an undefined statistic) becomes null, since bare NaN is not JSON and `jq` or
a browser rejects the whole file."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def strict(obj: Any) -> Any:
    """`obj` with every non-finite float replaced by None (containers copied, tuples as
    lists; numpy scalars as Python numbers)."""
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    if hasattr(obj, "item") and getattr(obj, "ndim", None) == 0:  # a numpy scalar
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj: Any, **kwargs) -> str:
    """`json.dumps` of `strict(obj)`; a NaN that slips through is an error, not output."""
    return json.dumps(strict(obj), allow_nan=False, **kwargs)


def write(path: Path, obj: Any) -> None:
    """Atomic: indented strict JSON to a temp file beside `path`, renamed over it."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(dumps(obj, indent=2) + "\n")
    tmp.replace(path)
