"""A library of clips with per-clip weights; batched sampling of (clip, time) and frames.

Pure data code: it never imports the simulator. Clips must carry forward kinematics
(`body_pos`), attached beforehand by `motionprior.sim.kinematics.with_kinematics`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from motionprior.motion.motion import Motion, blend_frames, frame_arrays, wrap_times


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
