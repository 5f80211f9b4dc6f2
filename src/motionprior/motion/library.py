"""A library of clips with per-clip weights; batched sampling of (clip, time) and frames.

Pure data code: it never imports the simulator. Clips must carry forward kinematics
(`body_pos`), attached beforehand by `motionprior.sim.kinematics.with_kinematics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion, blend_frames, frame_arrays, wrap_times
from motionprior.motion.validate import did_you_mean
from motionprior.motion.yaml_input import check_mapping, finite_number, read_yaml


class MotionLibrary:
    def __init__(self, motions: Sequence[Motion], weights: Sequence[float] | None = None):
        if not motions:
            raise ValueError("a motion library needs at least one clip")
        if any(m.body_pos is None for m in motions):
            raise ValueError("clips need forward kinematics (sim.kinematics.with_kinematics)")
        w = np.ones(len(motions)) if weights is None else np.asarray(weights, dtype=np.float64)
        if w.shape != (len(motions),) or np.any(w < 0) or w.sum() <= 0:
            raise ValueError("clip weights must be non-negative, one per clip, not all zero")
        self.motions = list(motions)
        self.weights = torch.as_tensor(w / w.sum(), dtype=torch.float64)
        tables = [frame_arrays(m) for m in motions]
        self._table = {k: np.concatenate([t[k] for t in tables]) for k in tables[0]}
        counts = np.array([m.num_frames for m in motions])
        self._start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self._frames = counts
        self._fps = np.array([m.fps for m in motions])
        self.durations = np.array([m.duration for m in motions])
        self.loops = np.array([m.loop for m in motions])
        self._cycle = np.stack([m.cycle_offset for m in motions])

    @property
    def num_clips(self) -> int:
        return len(self.motions)

    def sample_clips(self, n: int, generator: torch.Generator | None = None) -> np.ndarray:
        return torch.multinomial(self.weights, n, replacement=True, generator=generator).numpy()

    def sample_times(self, clips: np.ndarray, generator: torch.Generator | None = None,
                     end_margin: float = 0.0) -> np.ndarray:
        """Uniform times in [0, duration - end_margin] of each clip."""
        u = torch.rand(len(clips), generator=generator, dtype=torch.float64).numpy()
        return u * np.maximum(self.durations[clips] - end_margin, 0.0)

    def state(self, clips: np.ndarray, times: np.ndarray) -> dict[str, np.ndarray]:
        """Interpolated states (numpy, float64) of clips at times; loops wrap with offsets."""
        clips = np.asarray(clips, dtype=np.int64)
        f0, a, cycles = wrap_times(times, self.durations[clips], self._fps[clips],
                                   self._frames[clips], self.loops[clips])
        g0 = self._start[clips] + f0
        return blend_frames(self._table, g0, g0 + 1, a, cycles[:, None] * self._cycle[clips])


_MANIFEST_KEYS = ("motions",)
_ENTRY_KEYS = ("file", "weight")


def read_manifest(path: str | Path) -> list[tuple[str, float]]:
    """A YAML manifest: `motions: [{file: PATH_OR_BUILTIN_NAME, weight: 1.0}, ...]`.

    Strict: unknown keys (a misspelt `weigth:`) are errors naming the key and the closest known
    one; `file` is a non-empty string, `weight` (default 1) a finite number >= 0, not a bool,
    and not every weight is 0. Relative file paths are resolved against the manifest's folder.
    """
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        got = "an empty file" if data is None else f"a {type(data).__name__}"
        raise MotionFileError(path, f"manifest must be a mapping with a 'motions' list, got {got}")
    for key in data:
        if key not in _MANIFEST_KEYS:
            raise MotionFileError(path, f"unknown key {key!r}{did_you_mean(key, _MANIFEST_KEYS)}"
                                  "; a manifest has only 'motions'")
    items = data.get("motions")
    if not isinstance(items, list) or not items:
        got = type(items).__name__ if items is not None else "nothing"
        raise MotionFileError(path, f"manifest needs a non-empty 'motions' list, got {got}")
    out = []
    for i, item in enumerate(items):
        out.append(_manifest_entry(path, i, item))
    if not any(w > 0 for _, w in out):
        raise MotionFileError(path, "every motion has weight 0; at least one must be positive")
    return out


def _manifest_entry(path: Path, i: int, item: object) -> tuple[str, float]:
    where = f"motions[{i}]"
    item = check_mapping(path, where, item, _ENTRY_KEYS, "{file: walk, weight: 1}",
                         "; entries have file, weight")
    if "file" not in item:
        raise MotionFileError(path, f"{where} needs a 'file' entry")
    f = item["file"]
    if not isinstance(f, str) or not f.strip() or "\0" in f:
        raise MotionFileError(path, f"{where} file must be a non-empty path or clip name, got "
                              f"{type(f).__name__} {f!r:.40}")
    weight = finite_number(path, where, "weight", item.get("weight", 1.0))
    resolved = path.parent / f
    return (str(resolved) if resolved.exists() else f, float(weight))
