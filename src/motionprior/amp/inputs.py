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


@dataclass(frozen=True)
class StyleInput:
    name: str
    features: Callable[[F.KinState], torch.Tensor]
    window: int  # number of consecutive states
    weight: float  # share of r_S
    layout: F.StateLayout = F.LAYOUT

    def __call__(self, windows: torch.Tensor) -> torch.Tensor:
        """(B, H, layout.dim) state windows -> (B, window * feature_dim) inputs, from the
        window's last `window` states."""
        w = windows[:, -self.window:]
        return self.featurise(w).reshape(w.shape[0], -1)

    def featurise(self, states: torch.Tensor) -> torch.Tensor:
        """(..., layout.dim) packed states -> (..., feature_dim): each state on its own, so a
        rollout's states are featurised once and windows built from their features."""
        f = self.features(self.layout.unpack(states))  # unpack flattens the leading dims
        return f.reshape(*states.shape[:-1], f.shape[-1])

    def dim(self) -> int:
        return self.window * F.feature_dim(self.features, self.layout)


def plain_amp(layout: F.StateLayout = F.LAYOUT) -> list[StyleInput]:
    return [StyleInput("amp", F.amp_features, 2, 1.0, layout)]


def hierarchical(window: int = 10, beta: float = 0.5,
                 layout: F.StateLayout = F.LAYOUT) -> list[StyleInput]:
    """r_S = beta r_L + (1 - beta) r_H."""
    return [StyleInput("local", F.local_features, 2, beta, layout),
            StyleInput("global", F.global_features, window, 1.0 - beta, layout)]
