"""How the task reward r_G and style reward r_S mix into the PPO reward.

Every rule is a small object with the same interface (Weighting): combine per-step rewards, and
update once per PPO iteration from the iteration's mean rewards. The adaptive rules assume both
rewards lie in [0, 1] so that L = 1 - mean(r) measures the distance to each optimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

from torch import Tensor


class Weighting(Protocol):
    @property
    def alpha(self) -> float:
        """Share of the style term in the mixed reward."""
        ...

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor: ...

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None: ...

    def state_dict(self) -> dict: ...

    def load_state_dict(self, state: dict) -> None: ...

    def metrics(self) -> dict[str, float]: ...


class _LossTracker:
    """EMA of L_G = 1 - mean(r_G) and L_S = 1 - mean(r_S); the first update sets the EMA."""

    def __init__(self, ema: float) -> None:
        if not 0.0 <= ema < 1.0:
            raise ValueError(f"ema must be in [0, 1), got {ema}")
        self.ema = ema
        self.l_task: float | None = None
        self.l_style: float | None = None

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        self.l_task = self._smooth(self.l_task, mean_r_task)
        self.l_style = self._smooth(self.l_style, mean_r_style)

    def _smooth(self, old: float | None, mean_r: float | None) -> float | None:
        if mean_r is None:
            return old
        # clipped so that a reward scaled beyond [0, 1] (bce x 2) cannot make a loss negative
        new = 1.0 - min(max(float(mean_r), 0.0), 1.0)
        return new if old is None else self.ema * old + (1.0 - self.ema) * new

    def metrics(self) -> dict[str, float]:
        nan = math.nan
        return {
            "L_G": nan if self.l_task is None else self.l_task,
            "L_S": nan if self.l_style is None else self.l_style,
        }


def _check_bounds(alpha0: float, alpha_min: float, alpha_max: float) -> None:
    if not 0.0 <= alpha_min <= alpha0 <= alpha_max <= 1.0:
        raise ValueError(
            f"need 0 <= alpha_min <= alpha0 <= alpha_max <= 1, "
            f"got {alpha_min}, {alpha0}, {alpha_max}"
        )


class FixedWeighting:
    """Plain AMP: r = w_G r_G + w_S r_S. r_task None means a style-only run."""

    def __init__(self, w_task: float, w_style: float) -> None:
        if w_task + w_style <= 0:
            raise ValueError(f"w_task + w_style must be positive, got {w_task} + {w_style}")
        self.w_task, self.w_style = w_task, w_style
        self._losses = _LossTracker(ema=0.0)  # logging only: last iteration's raw losses

    @property
    def alpha(self) -> float:
        return self.w_style / (self.w_task + self.w_style)

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        if r_task is None:
            return self.w_style * r_style
        return self.w_task * r_task + self.w_style * r_style

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        self._losses.update(mean_r_task, mean_r_style)

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass

    def metrics(self) -> dict[str, float]:
        return {"alpha": self.alpha, **self._losses.metrics()}


class _AlphaMix:
    """State shared by the alpha rules: r = (1 - alpha) w_G r_G + alpha w_S r_S.

    Composed into AdaptiveWeighting and RatioWeighting, which only differ in how alpha moves.
    """

    def __init__(
        self,
        w_task: float,
        w_style: float,
        alpha_min: float,
        alpha_max: float,
        ema: float,
        alpha0: float,
        eps: float,
        rule: str,
    ) -> None:
        _check_bounds(alpha0, alpha_min, alpha_max)
        self.w_task, self.w_style = w_task, w_style
        self.alpha_min, self.alpha_max, self.eps = alpha_min, alpha_max, eps
        self.alpha = alpha0
        self.losses = _LossTracker(ema)
        self.rule = rule

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        if r_task is None:
            raise ValueError(f"{self.rule} weighting needs a task reward")
        a = self.alpha
        return (1.0 - a) * self.w_task * r_task + a * self.w_style * r_style

    def smoothed_losses(self, mean_r_task: float | None, mean_r_style: float) -> tuple[float, ...]:
        """Fold this iteration's mean rewards into the EMAs and return (L_G, L_S)."""
        if mean_r_task is None:
            raise ValueError(f"{self.rule} weighting needs a task reward")
        self.losses.update(mean_r_task, mean_r_style)
        assert self.losses.l_task is not None and self.losses.l_style is not None
        return self.losses.l_task, self.losses.l_style

    def set_alpha(self, a: float) -> None:
        self.alpha = min(max(a, self.alpha_min), self.alpha_max)

    def state_dict(self) -> dict:
        return {"alpha": self.alpha, "L_G": self.losses.l_task, "L_S": self.losses.l_style}

    def load_state_dict(self, state: dict) -> None:
        self.alpha = float(state["alpha"])
        self.losses.l_task, self.losses.l_style = state["L_G"], state["L_S"]

    def metrics(self) -> dict[str, float]:
        return {"alpha": self.alpha, **self.losses.metrics()}


class AdaptiveWeighting:
    """alpha <- clip(alpha + eta (L_S - L_G) / (L_S + L_G + eps), alpha_min, alpha_max).

    r = (1 - alpha) w_G r_G + alpha w_S r_S. L_G = 1 - mean(r_G) and L_S = 1 - mean(r_S) are
    EMA-smoothed once per iteration (the first update sets the EMA). The weight moves toward
    whichever objective is further from its optimum, by at most eta per iteration.
    This rule is ours (not from the AMP paper), as is RatioWeighting.
    """

    def __init__(
        self,
        w_task: float,
        w_style: float,
        eta: float = 0.05,
        alpha_min: float = 0.1,
        alpha_max: float = 0.9,
        ema: float = 0.9,
        alpha0: float = 0.5,
        eps: float = 1e-8,
    ) -> None:
        self.eta = eta
        self._mix = _AlphaMix(w_task, w_style, alpha_min, alpha_max, ema, alpha0, eps, "adaptive")

    @property
    def alpha(self) -> float:
        return self._mix.alpha

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        return self._mix.combine(r_task, r_style)

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        l_g, l_s = self._mix.smoothed_losses(mean_r_task, mean_r_style)
        self._mix.set_alpha(self.alpha + self.eta * (l_s - l_g) / (l_s + l_g + self._mix.eps))

    def state_dict(self) -> dict:
        return self._mix.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self._mix.load_state_dict(state)

    def metrics(self) -> dict[str, float]:
        return self._mix.metrics()


class RatioWeighting:
    """alpha tracks L_S / (L_S + L_G + eps): alpha <- clip(ema alpha + (1 - ema) target).

    r = (1 - alpha) w_G r_G + alpha w_S r_S, with L_G, L_S EMA-smoothed as in
    AdaptiveWeighting; the same ema then smooths alpha itself. This rule is ours.
    """

    def __init__(
        self,
        w_task: float,
        w_style: float,
        alpha_min: float = 0.1,
        alpha_max: float = 0.9,
        ema: float = 0.9,
        alpha0: float = 0.5,
        eps: float = 1e-8,
    ) -> None:
        self.ema = ema
        self._mix = _AlphaMix(w_task, w_style, alpha_min, alpha_max, ema, alpha0, eps, "ratio")

    @property
    def alpha(self) -> float:
        return self._mix.alpha

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        return self._mix.combine(r_task, r_style)

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        l_g, l_s = self._mix.smoothed_losses(mean_r_task, mean_r_style)
        target = l_s / (l_s + l_g + self._mix.eps)
        self._mix.set_alpha(self.ema * self.alpha + (1.0 - self.ema) * target)

    def state_dict(self) -> dict:
        return self._mix.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self._mix.load_state_dict(state)

    def metrics(self) -> dict[str, float]:
        return self._mix.metrics()


@dataclass
class WeightingConfig:
    rule: Literal["fixed", "adaptive", "ratio"] = "fixed"
    """fixed: r = w_task r_G + w_style r_S (plain AMP).
    adaptive: r = (1-a) w_task r_G + a w_style r_S, a stepped toward the worse objective.
    ratio: same mix, a tracks L_S / (L_S + L_G). Both need a task reward in [0, 1]."""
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
    """EMA factor smoothing L_G, L_S across iterations (and alpha in the ratio rule)."""
    alpha0: float = 0.5
    """Initial alpha of the adaptive and ratio rules."""


def make_weighting(cfg: WeightingConfig, has_task: bool) -> Weighting:
    if cfg.rule == "fixed":
        return FixedWeighting(cfg.w_task if has_task else 0.0, cfg.w_style)
    if not has_task:
        raise ValueError(
            f"{cfg.rule} weighting needs a task reward: it balances task against style, but "
            "this task has none; use --task heading or weighting.rule fixed"
        )
    if cfg.rule == "adaptive":
        return AdaptiveWeighting(
            cfg.w_task, cfg.w_style, cfg.eta, cfg.alpha_min, cfg.alpha_max, cfg.ema, cfg.alpha0
        )
    if cfg.rule == "ratio":
        return RatioWeighting(
            cfg.w_task, cfg.w_style, cfg.alpha_min, cfg.alpha_max, cfg.ema, cfg.alpha0
        )
    raise ValueError(f"unknown weighting rule {cfg.rule!r}; expected fixed, adaptive or ratio")
