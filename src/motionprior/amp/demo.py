"""The discriminator's data samples: windows of reference states, drawn from the motion
library and built by the same state layout as the simulated windows (`ImitationEnv.history`),
so the same feature functions see demo and policy states alike."""

from __future__ import annotations

import numpy as np
import torch

from motionprior.env import features as F
from motionprior.env.imitation import reference_state
from motionprior.motion.library import MotionLibrary


def data_windows(library: MotionLibrary, n: int, history: int, dt: float,
                 generator: torch.Generator, device: torch.device | str = "cpu",
                 layout: F.StateLayout = F.LAYOUT) -> torch.Tensor:
    """(n, history, layout.dim) windows of reference states, the discriminator's data samples,
    built by the same state layout and feature functions as the simulated windows.

    A window ends at a uniform time of its clip; on a non-looping clip it must also start
    inside the clip, so its end lies in [span, duration] (else windows freeze at the clip's
    ends, where the library clamps time)."""
    clips = library.sample_clips(n, generator)
    span = dt * (history - 1)
    lead = np.where(library.loops[clips], 0.0, np.minimum(span, library.durations[clips]))
    times = library.sample_times(clips, generator, end_margin=lead) + lead
    past = times[:, None] - dt * np.arange(history - 1, -1, -1)[None, :]
    s = reference_state(library, np.repeat(clips, history), past.reshape(-1))
    vec = layout.pack(F.KinState.from_motion_state(s, device))
    return vec.reshape(n, history, layout.dim)
