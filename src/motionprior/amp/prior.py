"""Adversarial motion prior: one or more discriminators whose rewards mix into r_S.

Plain AMP is a single term with weight 1. A hierarchical prior is e.g. a 'local' term on
short transitions and a 'global' term on long windows with weights beta and 1 - beta. Each term
owns its discriminator, optimizer and replay buffer, so terms never interact during training.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import Tensor

from motionprior.amp.discriminator import (
    Discriminator,
    DiscriminatorConfig,
    disc_loss,
    gradient_penalty,
    style_reward,
)
from motionprior.amp.replay import ReplayBuffer
from motionprior.nn import distributed
from motionprior.nn.normalizer import MeanAbsNorm

DataFn = Callable[[int], list[Tensor]]
"""data_inputs_fn(n) -> one (n, D_in_k) tensor of motion-capture inputs per term, in term order."""


@dataclass
class StyleTerm:
    name: str
    """Key in metrics and checkpoints, e.g. 'amp', 'local', 'global'."""
    disc: Discriminator
    weight: float
    """Contribution of this term's reward to r_S; weights of a prior sum to 1."""
    optimizer: torch.optim.Optimizer
    replay: ReplayBuffer
    differential: bool = False
    """ADD's term (`amp.differential`): its inputs are differences from the reference and its
    data the zero vector, so its normaliser (mean |x|) learns from the policy's fresh samples
    only and the gradient penalty is taken on the policy's samples: at the one data point it
    would not keep D smooth where the policy is."""

    @classmethod
    def build(
        cls,
        name: str,
        in_dim: int,
        weight: float = 1.0,
        cfg: DiscriminatorConfig | None = None,
        device: torch.device | str = "cpu",
        differential: bool = False,
    ) -> StyleTerm:
        cfg = cfg or DiscriminatorConfig()
        norm = MeanAbsNorm(in_dim) if differential else None
        disc = Discriminator(in_dim, cfg, norm).to(device)
        # Plain Adam: weight decay is an explicit L2 term in the loss (see DiscriminatorConfig).
        opt = torch.optim.Adam(disc.parameters(), lr=cfg.lr)
        return cls(name, disc, weight, opt, ReplayBuffer(in_dim, cfg.replay_size, device),
                   differential)

    def observe(self, x: Tensor) -> None:
        """A rollout's policy inputs: into the replay (and, ADD, into its normaliser)."""
        if self.differential:
            self.disc.norm.update(x)
        self.replay.insert(x)

    def reward(self, x: Tensor) -> Tensor:
        cfg = self.disc.cfg
        with torch.no_grad():
            return style_reward(self.disc(x), cfg.loss, cfg.reward_scale)

    def step(self, x_data: Tensor, x_policy: Tensor) -> dict[str, float]:
        """One discriminator gradient step; returns this step's metrics."""
        disc, cfg = self.disc, self.disc.cfg
        if disc.norm is not None and not self.differential:
            disc.norm.update(torch.cat([x_data, x_policy]))
        d_data, d_policy = disc(x_data), disc(x_policy)
        loss = disc_loss(d_data, d_policy, cfg.loss)
        gp = gradient_penalty(disc, x_policy if self.differential else x_data)
        logit_l2 = disc.head.weight.square().sum()
        l2 = sum(w.square().sum() for w in disc.weights())
        total = loss + cfg.grad_penalty * gp + cfg.logit_reg * logit_l2 + cfg.weight_decay * l2
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        distributed.average_gradients(disc.parameters())
        self.optimizer.step()
        with torch.no_grad():
            acc = 0.5 * ((d_data > 0).float().mean() + (d_policy < 0).float().mean())
            r = style_reward(d_policy, cfg.loss, cfg.reward_scale)
        return {
            "loss": loss.item(),
            "total_loss": total.item(),
            "grad_penalty": gp.item(),
            "d_data": d_data.mean().item(),
            "d_policy": d_policy.mean().item(),
            "accuracy": acc.item(),
            "reward": r.mean().item(),
        }


class AdversarialPrior:
    def __init__(self, terms: list[StyleTerm]) -> None:
        if not terms:
            raise ValueError("an adversarial prior needs at least one style term")
        names = [t.name for t in terms]
        if len(set(names)) != len(names):
            raise ValueError(f"style term names must be unique, got {names}")
        total = sum(t.weight for t in terms)
        if abs(total - 1.0) > 1e-6:
            raise ValueError(f"style term weights must sum to 1, got {total} for {names}")
        self.terms = terms

    def _check(self, inputs: list[Tensor]) -> None:
        if len(inputs) != len(self.terms):
            raise ValueError(f"expected {len(self.terms)} input tensors, got {len(inputs)}")

    def reward(self, inputs: list[Tensor]) -> tuple[Tensor, dict[str, Tensor]]:
        """r_S = sum_k w_k r_k (B,) and the per-term rewards, without gradient."""
        self._check(inputs)
        per_term = {t.name: t.reward(x) for t, x in zip(self.terms, inputs, strict=True)}
        r_s = sum(t.weight * per_term[t.name] for t in self.terms)
        return r_s, per_term

    def observe_policy(self, inputs: list[Tensor]) -> None:
        """Store a rollout's discriminator inputs in each term's replay buffer."""
        self._check(inputs)
        for t, x in zip(self.terms, inputs, strict=True):
            t.observe(x)

    def update(
        self, data_inputs_fn: DataFn, num_steps: int, generator: torch.Generator | None = None
    ) -> dict[str, float]:
        """num_steps discriminator steps per term; metrics are means over steps, '<term>/<key>'.

        Policy batches come from the replay buffers (call observe_policy first, so the freshest
        rollout is in them); data batches from data_inputs_fn, called once per step with the
        largest batch size among the terms and sliced per term.
        """
        for t in self.terms:
            if len(t.replay) == 0:
                raise RuntimeError(f"replay of {t.name!r} is empty: call observe_policy first")
        n_max = max(t.disc.cfg.batch_size for t in self.terms)
        sums: dict[str, float] = {}
        for _ in range(num_steps):
            data = data_inputs_fn(n_max)
            self._check(data)
            for t, x_data in zip(self.terms, data, strict=True):
                bs = t.disc.cfg.batch_size
                x_policy = t.replay.sample(bs, generator)
                x_data = x_data[:bs].to(x_policy)
                for k, v in t.step(x_data, x_policy).items():
                    key = f"{t.name}/{k}"
                    sums[key] = sums.get(key, 0.0) + v
        return {k: v / max(num_steps, 1) for k, v in sums.items()}

    def state_dict(self) -> dict:
        return {
            t.name: {
                "disc": t.disc.state_dict(),
                "optimizer": t.optimizer.state_dict(),
                "replay": t.replay.state_dict(),
            }
            for t in self.terms
        }

    def load_state_dict(self, state: dict) -> None:
        names = [t.name for t in self.terms]
        if sorted(state) != sorted(names):
            raise ValueError(f"checkpoint style terms {sorted(state)} do not match {names}")
        for t in self.terms:
            s = state[t.name]
            t.disc.load_state_dict(s["disc"])
            t.optimizer.load_state_dict(s["optimizer"])
            t.replay.load_state_dict(s["replay"])
