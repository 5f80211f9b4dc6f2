"""ADD, the adversarial differential discriminator (Zhang, ..., Peng, SIGGRAPH Asia 2025), as
one more style term: a tracking method whose discriminator learns how to weigh the errors.

Its input is the difference Delta = phi(reference) - phi(character) of `differential_features`
between the tracking env's time-synchronised (re-anchored) reference and the simulated state
at the same motion time. The only data sample is Delta = 0; the policy's samples are its
rollouts' Deltas (with replay). D learns the boundary between "no error" and the policy's
errors, so the reward it gives, the same `style_reward` as AMP's, grows as the error shrinks
along the directions D finds most telling. Choices, and why:

- Features: root position and orientation, hinge angles, key bodies relative to the root,
  root and hinge velocities: what DeepMimic's hand-weighted reward compares (pose, velocity,
  end effectors, root; its centre-of-mass term follows from the pose and velocities), so the two
  baselines see the same errors and differ only in who weighs them.
- Normaliser: each dimension divided by its running mean |Delta| (`MeanAbsNorm`, as
  MimicKit's), learned from the policy's fresh samples; zero stays zero.
- Loss: the run's `disc.loss` (bce, as the ADD paper and our AMP default; lsgan also works).
- Gradient penalty on the policy's samples (MimicKit's ADD): at the one data point it could
  not keep D from a cliff around zero that gives every real error the same zero reward.
  Weight `walk-add`'s `disc.grad_penalty` = 1, MimicKit's ADD humanoid value (AMP's is 5).
"""

from __future__ import annotations

import torch
from torch import Tensor

from motionprior.amp.prior import StyleTerm


def zero_data(n: int, dim: int, device: torch.device | str = "cpu") -> Tensor:
    """ADD's data batch: n copies of the zero difference."""
    return torch.zeros(n, dim, device=device)


def group_sensitivity(term: StyleTerm, deltas: Tensor, groups: dict[str, slice]
                      ) -> dict[str, float]:
    """The weight D implicitly puts on each feature group: the mean over samples and over the
    group's dimensions of |dD/dz|, z the normalised difference (each dimension in units of
    its mean |Delta|, so groups of different units compare)."""
    disc = term.disc
    z = disc.normalize(deltas).detach().requires_grad_(True)
    (grad,) = torch.autograd.grad(disc.logits(z).sum(), z)
    mean = grad.abs().mean(0)
    return {name: float(mean[sl].mean()) for name, sl in groups.items()}
