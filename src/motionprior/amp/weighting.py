"""How the task reward r_G and style reward r_S enter PPO.

Every rule is a small object with the same interface (`Weighting`): `combine` the per-step
rewards into PPO's reward channels, `channel_weights` says how PPO weighs those channels'
advantages, and `update` runs once per PPO iteration with the iteration's mean rewards.

- fixed: one channel r = w_G r_G + w_S r_S (plain AMP).
- adaptive (Adaptive AMP): one channel r = (1 - a) w_G r_G + a w_S r_S, a set from the two
  objectives' relative losses (`RelativeLosses`).
- normadv: two channels (r_G, r_S), each with its own value head and GAE, advantages
  standardised per channel and then mixed w_G A_G + w_S A_S (CompositeMotion, Xu et al. 2023).

Relative, not absolute, losses: the adversarial style reward has no fixed optimum (its level
moves with the discriminator; the bce reward lies in [0, 18]), so an absolute L_S cannot be
compared with L_G = 1 - r_G. Each objective is measured against its own recent history.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import torch
from torch import Tensor

_FLOOR = 1e-6  # mean rewards below this count as this (keeps ratios finite)


class Weighting(Protocol):
    channel_weights: tuple[float, ...]
    """PPO's reward channels and the weights of their standardised advantages."""

    @property
    def alpha(self) -> float:
        """Share of the style term (the effective one for multi-channel rules)."""
        ...

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        """(T, N) rewards -> (T, N) for one channel, (T, N, C) for C > 1 channels."""
        ...

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None: ...

    def state_dict(self) -> dict: ...

    def load_state_dict(self, state: dict) -> None: ...

    def metrics(self) -> dict[str, float]: ...


class RelativeLosses:
    """Relative loss of each objective k (G: task, S: style) from its mean rewards:

        m_k = EMA(mean r_k; ema)            recent level
        b_k = EMA(mean r_k; baseline_ema)   running baseline (slower)
        L_k = b_k / m_k

    L_k is 1 while objective k holds its level, > 1 while it falls behind its baseline, < 1
    while it improves: the inverse training rate of GradNorm against a running baseline rather
    than the first iteration (the style reward of an untrained discriminator says nothing
    about later levels). Scale-free: multiplying a reward by a constant leaves L_k unchanged.
    The first update sets both EMAs."""

    def __init__(self, ema: float = 0.9, baseline_ema: float = 0.99) -> None:
        if not 0.0 <= ema < 1.0 or not 0.0 <= baseline_ema < 1.0:
            raise ValueError(f"ema and baseline_ema must be in [0, 1), got {ema}, {baseline_ema}")
        if baseline_ema < ema:
            raise ValueError(f"baseline_ema ({baseline_ema}) must be >= ema ({ema}): the "
                             "baseline is the slower average")
        self.ema, self.baseline_ema = ema, baseline_ema
        self.recent: dict[str, float] = {}
        self.baseline: dict[str, float] = {}

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        for k, r in (("G", mean_r_task), ("S", mean_r_style)):
            if r is None:
                continue
            r = max(float(r), _FLOOR)
            for store, f in ((self.recent, self.ema), (self.baseline, self.baseline_ema)):
                store[k] = r if k not in store else f * store[k] + (1.0 - f) * r

    def loss(self, k: str) -> float:
        """L_k (nan before the first update of objective k)."""
        return self.baseline[k] / self.recent[k] if k in self.recent else math.nan

    def state_dict(self) -> dict:
        return {"recent": dict(self.recent), "baseline": dict(self.baseline)}

    def load_state_dict(self, state: dict) -> None:
        self.recent = {k: float(v) for k, v in state["recent"].items()}
        self.baseline = {k: float(v) for k, v in state["baseline"].items()}

    def metrics(self) -> dict[str, float]:
        return {"L_G": self.loss("G"), "L_S": self.loss("S"),
                "r_G_recent": self.recent.get("G", math.nan),
                "r_S_recent": self.recent.get("S", math.nan)}


class FixedWeighting:
    """Plain AMP: r = w_G r_G + w_S r_S. r_task None means a style-only run. The relative
    losses are tracked for logging only (what an adaptive rule would see)."""

    channel_weights = (1.0,)

    def __init__(self, w_task: float, w_style: float, losses: RelativeLosses | None = None):
        if w_task < 0 or w_style < 0 or w_task + w_style <= 0:
            raise ValueError(f"weights must be >= 0 with a positive sum, got {w_task}, {w_style}")
        self.w_task, self.w_style = w_task, w_style
        self.losses = losses or RelativeLosses()

    @property
    def alpha(self) -> float:
        return self.w_style / (self.w_task + self.w_style)

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        if r_task is None:
            return self.w_style * r_style
        return self.w_task * r_task + self.w_style * r_style

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        self.losses.update(mean_r_task, mean_r_style)

    def state_dict(self) -> dict:
        return {"losses": self.losses.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        if "losses" in state:  # checkpoints before the relative losses stored nothing
            self.losses.load_state_dict(state["losses"])

    def metrics(self) -> dict[str, float]:
        return {"alpha": self.alpha, **self.losses.metrics()}


class AdaptiveWeighting:
    """Adaptive AMP: r = (1 - a) w_G r_G + a w_S r_S, with once per iteration

        a* = a0 L_S / (a0 L_S + (1 - a0) L_G)
        a  <- clip(a + clip(a* - a, -eta, eta), a_min, a_max)

    from the relative losses L_G, L_S (`RelativeLosses`). The objective that falls behind its
    own baseline gains weight; when both hold their levels (L_G = L_S) the equilibrium is a0,
    in the interior, whatever the two rewards' scales."""

    channel_weights = (1.0,)

    def __init__(self, w_task: float, w_style: float, losses: RelativeLosses | None = None,
                 alpha0: float = 0.5, alpha_min: float = 0.1, alpha_max: float = 0.9,
                 eta: float = 0.05) -> None:
        if not 0.0 <= alpha_min <= alpha0 <= alpha_max <= 1.0 or not 0.0 < alpha0 < 1.0:
            raise ValueError(f"need 0 <= alpha_min <= alpha0 <= alpha_max <= 1 and 0 < alpha0 "
                             f"< 1, got {alpha_min}, {alpha0}, {alpha_max}")
        if eta <= 0:
            raise ValueError(f"eta must be positive, got {eta}")
        self.w_task, self.w_style = w_task, w_style
        self.losses = losses or RelativeLosses()
        self.alpha0, self.alpha_min, self.alpha_max, self.eta = alpha0, alpha_min, alpha_max, eta
        self.alpha = alpha0

    def target(self) -> float:
        """a* from the current relative losses."""
        l_g, l_s = self.losses.loss("G"), self.losses.loss("S")
        s = self.alpha0 * l_s
        return s / (s + (1.0 - self.alpha0) * l_g)

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        # r_task is never None here: make_weighting refuses this rule without a task
        a = self.alpha
        return (1.0 - a) * self.w_task * r_task + a * self.w_style * r_style

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        if mean_r_task is None:
            raise ValueError("adaptive weighting needs the task reward every iteration")
        self.losses.update(mean_r_task, mean_r_style)
        step = min(max(self.target() - self.alpha, -self.eta), self.eta)
        self.alpha = min(max(self.alpha + step, self.alpha_min), self.alpha_max)

    def state_dict(self) -> dict:
        return {"alpha": self.alpha, "losses": self.losses.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        if "losses" not in state:
            raise ValueError("checkpoint holds the superseded adaptive rule's state (alpha, "
                             "L_G, L_S); it cannot resume under the relative-loss rule")
        self.alpha = float(state["alpha"])
        self.losses.load_state_dict(state["losses"])

    def metrics(self) -> dict[str, float]:
        t = self.target() if self.losses.recent else math.nan
        return {"alpha": self.alpha, "alpha_target": t, **self.losses.metrics()}


class NormalizedAdvantageWeighting:
    """Two reward channels (task, style), each with its own value head and GAE in PPO; the
    advantages are standardised per channel and mixed w_G A_G + w_S A_S, so neither reward's
    scale decides its influence (CompositeMotion, Xu et al. 2023)."""

    def __init__(self, w_task: float, w_style: float, losses: RelativeLosses | None = None):
        if w_task <= 0 or w_style <= 0:
            raise ValueError(f"normadv needs positive w_task and w_style, got {w_task}, "
                             f"{w_style}")
        self.w_task, self.w_style = w_task, w_style
        self.channel_weights = (w_task, w_style)
        self.losses = losses or RelativeLosses()

    @property
    def alpha(self) -> float:
        return self.w_style / (self.w_task + self.w_style)

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        return torch.stack((r_task, r_style), dim=-1)

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        self.losses.update(mean_r_task, mean_r_style)

    def state_dict(self) -> dict:
        return {"losses": self.losses.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.losses.load_state_dict(state["losses"])

    def metrics(self) -> dict[str, float]:
        return {"alpha": self.alpha, **self.losses.metrics()}


@dataclass
class WeightingConfig:
    rule: Literal["fixed", "adaptive", "normadv"] = "fixed"
    """fixed: r = w_task r_G + w_style r_S (plain AMP).
    adaptive: r = (1-a) w_task r_G + a w_style r_S, a moved toward the objective whose reward
    falls behind its own running baseline (Adaptive AMP).
    normadv: separate value heads for r_G and r_S, advantages standardised per channel, then
    w_task A_G + w_style A_S. adaptive and normadv need a task reward."""
    w_task: float = 0.5
    """Task reward weight w_G (0 when the task has no reward)."""
    w_style: float = 0.5
    """Style reward weight w_S."""
    eta: float = 0.05
    """Adaptive rule: largest change of alpha per PPO iteration."""
    alpha_min: float = 0.1
    """Lower bound on alpha, so the style reward never switches off."""
    alpha_max: float = 0.9
    """Upper bound on alpha, so the task reward never switches off."""
    ema: float = 0.9
    """EMA factor of each objective's recent mean reward (about 10 iterations)."""
    baseline_ema: float = 0.99
    """EMA factor of each objective's running baseline (about 100 iterations); relative loss
    L = baseline / recent."""
    alpha0: float = 0.5
    """Initial alpha of the adaptive rule, and its equilibrium when L_G = L_S."""


def make_weighting(cfg: WeightingConfig, has_task: bool) -> Weighting:
    losses = RelativeLosses(cfg.ema, cfg.baseline_ema)
    if cfg.rule == "fixed":
        return FixedWeighting(cfg.w_task if has_task else 0.0, cfg.w_style, losses)
    if not has_task:
        raise ValueError(
            f"{cfg.rule} weighting needs a task reward: it balances task against style, but "
            "this task has none; use --task heading or weighting.rule fixed"
        )
    if cfg.rule == "adaptive":
        return AdaptiveWeighting(cfg.w_task, cfg.w_style, losses, cfg.alpha0, cfg.alpha_min,
                                 cfg.alpha_max, cfg.eta)
    if cfg.rule == "normadv":
        return NormalizedAdvantageWeighting(cfg.w_task, cfg.w_style, losses)
    raise ValueError(f"unknown weighting rule {cfg.rule!r}; expected fixed, adaptive or normadv")
