"""Discriminator inputs: which features, over how many states, with which reward weight.

A variant is a list of `StyleInput`s: plain AMP is one (AMP features of s_t, s_t+1);
hierarchical AMP is a local one (joint-level features of one transition) and a global one
(root-level features over a window of k states). Both demo and policy windows go through
the same feature functions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from motionprior.env import features as F
from motionprior.env.imitation import STATE_DIM, vec_to_state


@dataclass(frozen=True)
class StyleInput:
    name: str
    features: Callable[[F.KinState], torch.Tensor]
    window: int  # number of consecutive states
    weight: float  # share of r_S

    def __call__(self, windows: torch.Tensor) -> torch.Tensor:
        """(B, H, STATE_DIM) state windows -> (B, window * feature_dim) inputs (last states)."""
        w = windows[:, -self.window:]
        b = w.shape[0]
        return self.features(vec_to_state(w.reshape(-1, STATE_DIM))).reshape(b, -1)

    def dim(self) -> int:
        return self(torch.zeros(1, self.window, STATE_DIM)).shape[1]


def plain_amp() -> list[StyleInput]:
    return [StyleInput("amp", F.amp_features, 2, 1.0)]


def hierarchical(window: int = 10, beta: float = 0.5) -> list[StyleInput]:
    """r_S = beta r_L + (1 - beta) r_H."""
    return [StyleInput("local", F.local_features, 2, beta),
            StyleInput("global", F.global_features, window, 1.0 - beta)]
