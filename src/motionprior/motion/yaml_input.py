"""Strict reading of YAML files (dataset manifests): the file, its
mappings and its numbers, each problem a one-line `MotionFileError` naming the file and entry."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import yaml

from motionprior.motion.errors import MotionFileError
from motionprior.motion.validate import did_you_mean


def read_yaml(path: Path) -> object:
    """The file's data (safe loader only)."""
    try:
        return yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise MotionFileError(path, "file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MotionFileError(path, f"cannot read file ({e.__class__.__name__})") from None
    except yaml.YAMLError as e:
        raise MotionFileError(path, f"invalid YAML ({e.__class__.__name__})") from None
    except (ValueError, TypeError, RecursionError) as e:  # e.g. a date like 2020-13-45
        raise MotionFileError(path, f"invalid YAML ({e.__class__.__name__}: {e})") from None


def check_mapping(path: Path, where: str, item: object, keys: Iterable[str], example: str,
                  hint: str = "") -> dict:
    """`item` as a mapping whose keys are all among `keys`; `hint` follows an unknown key."""
    if not isinstance(item, dict):
        raise MotionFileError(path, f"{where} must be a mapping like {example}, got "
                              f"{type(item).__name__} {item!r:.40}")
    known = tuple(keys)
    for key in item:
        if key not in known:
            raise MotionFileError(path, f"{where}: unknown key {key!r}"
                                  f"{did_you_mean(key, known)}{hint}")
    return item


def finite_number(path: Path, where: str, key: str, value: object, low: float = 0.0) -> float:
    """`value` as a float: a finite number >= low (a bool is not a number here)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value) or value < low:
        raise MotionFileError(path, f"{where}: '{key}' must be a finite number >= {low:g}, "
                              f"got {type(value).__name__} {value!r:.40}")
    return float(value)
