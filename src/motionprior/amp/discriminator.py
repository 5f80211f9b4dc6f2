"""AMP discriminator: an MLP scoring transitions as motion-capture-like (data) or policy-made.

Its inputs are built by `amp.inputs.StyleInput`s from packed state windows (e.g.
concat(phi(s_t), phi(s_t+1)) or a k-step window); this module only sees (B, D_in) tensors.
Losses, gradient penalty and style reward are pure functions so that they can be tested on
hand values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from torch import Tensor, nn

from motionprior.nn.mlp import activation_layer
from motionprior.nn.normalizer import RunningNorm

Loss = Literal["lsgan", "bce"]


@dataclass
class DiscriminatorConfig:
    hidden: tuple[int, ...] = (256, 128)
    """Hidden layer widths of the discriminator MLP."""
    activation: Literal["relu", "elu", "tanh"] = "relu"
    """Hidden-layer nonlinearity."""
    loss: Loss = "bce"
    """lsgan: targets +1 (data) / -1 (policy), reward max(0, 1 - 0.25 (D-1)^2) (AMP paper).
    bce: logistic loss, reward -log(max(1 - sigmoid(D), 1e-4)) (GAIL-style)."""
    grad_penalty: float = 5.0
    """w_gp, weight of the gradient penalty on data samples: the most important AMP knob.
    Useful range about 0.1-10; larger gives a smoother, less sharp reward."""
    logit_reg: float = 0.01
    """Weight on the squared weights of the logit layer (IsaacGymEnvs disc_logit_reg).
    Keeps logits small so the reward does not saturate."""
    weight_decay: float = 1e-4
    """Weight on the squared weights of all layers (IsaacGymEnvs disc_weight_decay).
    Added to the loss as explicit L2 (optimizer is plain Adam, not AdamW)."""
    lr: float = 1e-4
    """Adam learning rate of the discriminator."""
    reward_scale: float = 2.0
    """Multiplier on the style reward (IsaacGymEnvs uses 2.0 with bce). The bce reward is
    unbounded above (-log(1e-4) x 2 ~ 18 at most); the adaptive rule measures each reward
    against its own running baseline, so this scale does not move alpha."""
    normalize_inputs: bool = True
    """Standardise inputs with a running mean/std of the data and policy samples.
    The statistics move on every discriminator step, never when computing rewards."""
    replay_size: int = 100_000
    """Capacity (transitions) of the replay buffer of past policy samples."""
    batch_size: int = 512
    """Data samples, and separately policy samples, per discriminator step."""
    steps_per_iter: int = 2
    """Discriminator gradient steps per PPO iteration (few: a discriminator that wins
    leaves the policy a reward with no signal)."""


class Discriminator(nn.Module):
    """MLP from a (normalised) AMP input to one logit per sample."""

    def __init__(self, in_dim: int, cfg: DiscriminatorConfig | None = None,
                 norm: nn.Module | None = None) -> None:
        """`norm`: the input normaliser (ADD's `MeanAbsNorm`); None: a `RunningNorm` when
        `cfg.normalize_inputs`, else none."""
        super().__init__()
        self.cfg = cfg or DiscriminatorConfig()
        self.in_dim = in_dim
        self.norm = norm if norm is not None else (
            RunningNorm(in_dim) if self.cfg.normalize_inputs else None)
        layers: list[nn.Module] = []
        width = in_dim
        for h in self.cfg.hidden:
            layers += [nn.Linear(width, h), activation_layer(self.cfg.activation)]
            width = h
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(width, 1)

    def normalize(self, x: Tensor) -> Tensor:
        return x if self.norm is None else self.norm(x)

    def logits(self, z: Tensor) -> Tensor:
        """Logits of already-normalised inputs z, shape (B,)."""
        return self.head(self.body(z)).squeeze(-1)

    def forward(self, x: Tensor) -> Tensor:
        return self.logits(self.normalize(x))

    def weights(self) -> list[Tensor]:
        """Weight matrices of every linear layer (biases excluded), for weight decay."""
        return [m.weight for m in self.modules() if isinstance(m, nn.Linear)]


def lsgan_loss(d_data: Tensor, d_policy: Tensor) -> Tensor:
    """Least-squares GAN loss with targets +1 for data and -1 for policy samples."""
    return 0.5 * (d_data - 1).square().mean() + 0.5 * (d_policy + 1).square().mean()


def bce_loss(d_data: Tensor, d_policy: Tensor) -> Tensor:
    """Mean of the two logistic losses (data label 1, policy label 0), on logits."""
    f = nn.functional.binary_cross_entropy_with_logits
    return 0.5 * (f(d_data, torch.ones_like(d_data)) + f(d_policy, torch.zeros_like(d_policy)))


def disc_loss(d_data: Tensor, d_policy: Tensor, loss: Loss) -> Tensor:
    if loss == "lsgan":
        return lsgan_loss(d_data, d_policy)
    if loss == "bce":
        return bce_loss(d_data, d_policy)
    raise ValueError(f"unknown discriminator loss {loss!r}; expected lsgan or bce")


def gradient_penalty(disc: Discriminator, x_data: Tensor) -> Tensor:
    """mean_B ||dD/dz||^2 on data samples (ADD: on the policy's), with create_graph so it can
    be minimised.

    z is the input the MLP sees, i.e. x after the running normaliser (the raw x when
    normalize_inputs is off). This follows MimicKit and IsaacGymEnvs: w_gp's usual 0.1-10 range
    is calibrated for standardised inputs, whereas a raw-space penalty would scale per feature
    with 1/std^2. The normaliser stats are treated as constants.
    """
    z = disc.normalize(x_data).detach().requires_grad_(True)
    (grad,) = torch.autograd.grad(disc.logits(z).sum(), z, create_graph=True)
    return grad.square().sum(-1).mean()


def style_reward(logits: Tensor, loss: Loss, scale: float = 1.0) -> Tensor:
    """Per-sample style reward from discriminator logits (no gradient)."""
    logits = logits.detach()
    if loss == "lsgan":
        r = (1 - 0.25 * (logits - 1).square()).clamp_min(0.0)
    elif loss == "bce":
        r = -torch.log((1 - torch.sigmoid(logits)).clamp_min(1e-4))
    else:
        raise ValueError(f"unknown discriminator loss {loss!r}; expected lsgan or bce")
    return scale * r
