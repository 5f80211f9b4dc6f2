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


def rollout_inputs(inp: StyleInput, bases: torch.Tensor, base_row: torch.Tensor,
                   start: torch.Tensor, states: torch.Tensor) -> torch.Tensor:
    """The style input of every step's window of a rollout, each state featurised once.

    `states` (T, N, D): each step's new state; `bases` (M, H, D): the histories episodes
    began from (the env's history at the rollout's start, and each reset world's refilled
    one); for each (step, world), `base_row` (T, N) is its episode's row of `bases` and
    `start` (T, N) the step of the episode's first new state. The window ending at step t
    holds the states of positions t - w + 1 .. t: a new state where the position is inside
    the episode, else its base's entry H - (start - position). Returns (T, N, w * F)."""
    t, n, _ = states.shape
    m, h, _ = bases.shape
    w = inp.window
    pool = torch.cat([inp.featurise(bases).reshape(m * h, -1),
                      inp.featurise(states).reshape(t * n, -1)])
    pos = (torch.arange(t)[:, None, None] - (w - 1) + torch.arange(w)[None, None, :]
           ).expand(t, n, w)
    begin = start[:, :, None].expand(t, n, w)
    world = torch.arange(n)[None, :, None].expand(t, n, w)
    new = m * h + pos * n + world
    old = base_row[:, :, None] * h + (pos - begin + h)
    index = torch.where(pos >= begin, new, old).to(pool.device)
    return pool[index.reshape(-1)].reshape(t, n, -1)
