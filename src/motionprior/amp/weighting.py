"""How the task reward r_G and style reward r_S mix into the PPO reward.

Every rule is a small object with the same interface (Weighting): combine per-step rewards, and
update once per PPO iteration from the iteration's mean rewards. The adaptive rules measure
each objective by L = 1 - mean(r) with mean(r) clipped to [0, 1]: the task reward lies there, the
style reward need not (bce x 2 reaches ~18), so L_S is 0 whenever mean(r_S) >= 1.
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


@dataclass(frozen=True)
class AdaptiveStep:
    """alpha <- alpha + eta (L_S - L_G) / (L_S + L_G + eps): toward the worse objective,
    by at most eta per iteration. This rule is ours (not from the AMP paper)."""

    eta: float = 0.05
    eps: float = 1e-8

    def __call__(self, alpha: float, l_g: float, l_s: float) -> float:
        return alpha + self.eta * (l_s - l_g) / (l_s + l_g + self.eps)


@dataclass(frozen=True)
class RatioStep:
    """alpha <- ema alpha + (1 - ema) L_S / (L_S + L_G + eps). Also ours."""

    ema: float = 0.9
    eps: float = 1e-8

    def __call__(self, alpha: float, l_g: float, l_s: float) -> float:
        return self.ema * alpha + (1.0 - self.ema) * l_s / (l_s + l_g + self.eps)


class AlphaWeighting:
    """r = (1 - alpha) w_G r_G + alpha w_S r_S, alpha moved once per iteration by `step`.

    L_G = 1 - mean(r_G) and L_S = 1 - mean(r_S) are EMA-smoothed (the first update sets the
    EMA); `step` proposes the new alpha, which is clipped to [alpha_min, alpha_max].
    """

    def __init__(self, w_task: float, w_style: float, step: AdaptiveStep | RatioStep,
                 alpha_min: float = 0.1, alpha_max: float = 0.9, ema: float = 0.9,
                 alpha0: float = 0.5) -> None:
        _check_bounds(alpha0, alpha_min, alpha_max)
        self.w_task, self.w_style, self.step = w_task, w_style, step
        self.alpha_min, self.alpha_max = alpha_min, alpha_max
        self.alpha = alpha0
        self.losses = _LossTracker(ema)
        self.rule = "adaptive" if isinstance(step, AdaptiveStep) else "ratio"

    def combine(self, r_task: Tensor | None, r_style: Tensor) -> Tensor:
        # r_task is never None here: make_weighting refuses alpha rules without a task
        a = self.alpha
        return (1.0 - a) * self.w_task * r_task + a * self.w_style * r_style

    def update(self, mean_r_task: float | None, mean_r_style: float) -> None:
        self.losses.update(mean_r_task, mean_r_style)
        assert self.losses.l_task is not None and self.losses.l_style is not None
        proposed = self.step(self.alpha, self.losses.l_task, self.losses.l_style)
        self.alpha = min(max(proposed, self.alpha_min), self.alpha_max)

    def state_dict(self) -> dict:
        return {"alpha": self.alpha, "L_G": self.losses.l_task, "L_S": self.losses.l_style}

    def load_state_dict(self, state: dict) -> None:
        self.alpha = float(state["alpha"])
        self.losses.l_task, self.losses.l_style = state["L_G"], state["L_S"]

    def metrics(self) -> dict[str, float]:
        return {"alpha": self.alpha, **self.losses.metrics()}


def AdaptiveWeighting(w_task: float, w_style: float, eta: float = 0.05,  # noqa: N802
                      alpha_min: float = 0.1, alpha_max: float = 0.9, ema: float = 0.9,
                      alpha0: float = 0.5, eps: float = 1e-8) -> AlphaWeighting:
    """Adaptive AMP's weighting: `AlphaWeighting` with the `AdaptiveStep` rule."""
    return AlphaWeighting(w_task, w_style, AdaptiveStep(eta, eps), alpha_min, alpha_max, ema,
                          alpha0)


def RatioWeighting(w_task: float, w_style: float, alpha_min: float = 0.1,  # noqa: N802
                   alpha_max: float = 0.9, ema: float = 0.9, alpha0: float = 0.5,
                   eps: float = 1e-8) -> AlphaWeighting:
    """`AlphaWeighting` with the `RatioStep` rule (the same ema smooths losses and alpha)."""
    return AlphaWeighting(w_task, w_style, RatioStep(ema, eps), alpha_min, alpha_max, ema,
                          alpha0)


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
